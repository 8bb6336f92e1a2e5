"""The benchmark teacher's demonstrations of insert, contour, turn and hand-over
(execute.py `teach`), in position control through the commands, in the unchanged scene
(it knows the scene: it is the person), and the simulated person of a hand-over.

A leg is (duration [s], end point, end orientation or None: kept, gripper opening 0
open .. 1 closed or None: kept); the targets go along it linearly (the orientation by
slerp).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kroco_ros.core.geometry import axis_angle_quat, quat_mul

from ..robot import FINGER_MAX_OPENING

K_LIN = 1500.0  # the commanded arm's spring [N/m]
UP = np.array([0.0, 0.0, 1.0])

Leg = tuple  # (duration, point, orientation | None, opening | None)
TURN_START_S = 4.4  # the teacher's turn begins (the handle grasped)


def plan_insert(env, start, q0, force: float) -> list[Leg]:
    """A peg (the held cylinder) landed on the block beside the hole, slid over to it (the
    teacher feels for it), pushed in to the bottom, held there, pulled out."""
    c = env.centre
    top = float(env.params['top'])
    bottom = float(env.params['bottom'])
    over = np.array([c[0] + 0.008, c[1], top])
    on = over - [0.0, 0.0, 0.002]  # 3 N on the rim
    # Past the centre: friction holds the peg back against the spring (about 1.5 mm).
    centred = np.array([c[0] - 0.002, c[1], top - 0.002])
    pressed = np.array([c[0], c[1], bottom - force / K_LIN - 0.0005])
    up = np.array([c[0], c[1], top + 0.08])
    return [
        (2.0, over + 0.01 * UP, None, None),
        (1.0, on, None, None),
        (0.8, centred, None, None),
        (1.5, pressed, None, None),
        (1.2, pressed, None, None),
        (1.5, up, None, None),
    ]


def plan_contour(env, start, q0, force: float) -> list[Leg]:
    """The held cylinder's side pressed on a box's side facing the robot (-x), along it in
    +y, round the rounded corner and on along the next side (+y face) in +x; off."""
    c = env.centre
    sx, sy, sz = (float(v) for v in env.params['size'])
    rc = float(env.params['corner_radius'])
    r_tool = 0.0125
    inset = min(force / K_LIN, 0.006)
    x_face = c[0] - sx / 2
    z = max(sz / 2, 0.03)
    y0 = c[1] - 0.02
    x_in = x_face - r_tool + inset  # the tool axis pressed into the face
    legs: list[Leg] = [
        (1.5, np.array([x_face - 0.08, y0, sz + 0.03]), None, None),
        (1.5, np.array([x_face - 0.08, y0, z]), None, None),
        (1.6, np.array([x_in, y0, z]), None, None),
        (0.5, np.array([x_in, y0, z]), None, None),
    ]
    y_corner = c[1] + sy / 2 - rc
    legs.append(((y_corner - y0) / 0.02, np.array([x_in, y_corner, z]), None, None))
    centre = np.array([x_face + rc, y_corner, z])
    radius = rc + r_tool - inset
    for k in range(1, 7):
        a = np.pi + k * (np.pi / 2) / 6  # from -x round to +y
        p = centre + radius * np.array([np.cos(a), -np.sin(a), 0.0])
        legs.append((radius * (np.pi / 12) / 0.02, p, None, None))
    y_in = c[1] + sy / 2 + r_tool - inset
    legs += [
        (1.5, np.array([x_face + rc + 0.03, y_in, z]), None, None),
        (0.3, np.array([x_face + rc + 0.03, y_in, z]), None, None),
        (1.0, np.array([x_face + rc + 0.03, y_in + 0.03, z]), None, None),
        (1.5, np.array([x_face + rc + 0.03, y_in + 0.03, sz + 0.05]), None, None),
    ]
    return legs


def plan_turn(env, start, q0, angle: float) -> list[Leg]:
    """A valve's handle grasped from above with the fingers opened, turned `angle` about
    the vertical spindle, let go, the hand lifted."""
    c = env.centre
    z = float(env.params['knob_centre_z']) - 0.006
    at = np.array([c[0], c[1], z])
    above = at + 0.05 * UP
    turned = quat_mul(axis_angle_quat(UP, angle), q0)
    assert abs(sum((1.0, 1.0, 1.2, 1.2)) - TURN_START_S) < 1e-9
    return [
        (1.0, above, None, 0.0),
        (1.0, above, None, 0.0),
        (1.2, at, None, 0.0),
        (1.2, at, None, 1.0),  # closing on the handle
        (abs(angle) / 0.6, at, turned, 1.0),
        (0.3, at, turned, 1.0),
        (1.2, at, turned, 0.0),  # letting go
        (1.2, above, turned, 0.0),
    ]


def plan_hand_over(env, start, q0) -> list[Leg]:
    """The teacher holds the tool out where the person takes it, opens the fingers when the
    person has pulled (`HANDOVER_OPEN_S` after the start) and draws back."""
    c = env.centre
    meet = np.array([c[0], c[1], 0.3])
    return [
        (HANDOVER_MEET_S, meet, None, None),
        (HANDOVER_OPEN_S - HANDOVER_MEET_S, meet, None, None),
        (0.8, meet, None, 0.0),
        (1.0, meet + 0.04 * UP, None, 0.0),
    ]


HANDOVER_MEET_S = 1.5  # the teacher's hand-over pose is reached
HANDOVER_PULL_S = 2.5  # the person starts pulling in the teacher's demonstration
HANDOVER_OPEN_S = 3.2  # and the teacher opens the fingers


@dataclass
class Person:
    """A person's hand on the held tool (hand-over): from `t_start` (None: when `start()`
    is called, plus `delay`) the pull along `direction` rises over `rise` s to `force` N
    at the tool's tip; it stops once the fingers have opened by 1 cm (the person has it).
    `crossed` is when the pull first reached `threshold` (None: never)."""

    direction: np.ndarray
    force: float
    rise: float = 0.3
    t_start: float | None = None
    delay: float = 0.0
    threshold: float = float('inf')
    along: np.ndarray | None = None  # the pull is measured along this (None: direction)
    crossed: float | None = None
    released: float | None = None
    log: list[tuple[float, float]] = field(default_factory=list)

    def start(self, t: float) -> None:
        if self.t_start is None:
            self.t_start = t + self.delay

    def __call__(self, session, t: float) -> list[tuple[np.ndarray, np.ndarray]]:
        r = session.robot
        if self.released is None and r.opening > self._opening0(r) + 0.01:
            self.released = t
        if self.t_start is None or t < self.t_start or self.released is not None:
            return []
        f = self.force * min((t - self.t_start) / max(self.rise, 1e-3), 1.0)
        d = np.asarray(self.direction, dtype=float)
        share = 1.0 if self.along is None else float(d @ np.asarray(self.along, dtype=float))
        if f * share >= self.threshold and self.crossed is None:
            self.crossed = t
        return [(f * np.asarray(self.direction, dtype=float), r.tcp_pos_w.copy())]

    def _opening0(self, r) -> float:
        if not hasattr(self, '_w0'):
            self._w0 = float(min(r.opening, FINGER_MAX_OPENING))
        return self._w0
