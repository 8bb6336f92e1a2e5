"""Gripper state from the finger joints of a `sensor_msgs/JointState` (real grippers).

Real grippers publish their fingers as joints, not as a grasp status: franka_gripper
publishes `fr3_finger_joint1/2` (each finger's distance from the centre, so the opening is
their sum) and no effort. The KROCO columns want the finger distance normalised
(0 = open .. 1 = closed) and a grasp status, so both are derived here from the opening
and, where the driver reports it, the effort:

- MOVING while the opening changes faster than `moving_speed` [m/s];
- else HOLDING when the fingers press (|effort| summed over the fingers above
  `holding_effort`) and are not closed on nothing (opening above `closed_width`);
- without efforts (franka_gripper): HOLDING when the fingers rest between closed and open
  (an object keeps them apart), NO_OBJECT at either end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from .parameters import Allowed, Items, Number, ParameterError, Text, check_fields

NO_OBJECT, MOVING, HOLDING = -1, 0, 1


@dataclass(frozen=True)
class FingerParams:
    joints: tuple[str, ...] = ('fr3_finger_joint1', 'fr3_finger_joint2')
    open_width: float = 0.08  # opening (sum of the joint positions) fully open [m]
    closed_width: float = 0.002  # at or below: closed on nothing [m]
    open_margin: float = 0.002  # this close to open_width counts as open [m]
    holding_effort: float = 1.0  # summed |effort| above this: pressing on an object [N]
    moving_speed: float = 0.005  # opening changing faster: moving [m/s]

    # The segmenter's parameters gripper_joints, gripper_open_width, ... (core/parameters.py):
    # a gripper has a few finger joints; the widths are sums of joint positions (metres,
    # or radians for a revolute finger), so up to 10; efforts up to 10 kN.
    PARAMETER_PREFIX: ClassVar[str] = 'gripper_'
    ALLOWED: ClassVar[dict[str, Allowed]] = {
        'joints': Items(Text(256, empty=False), 1, 16),
        'open_width': Number(above=0, hi=10),
        'closed_width': Number(lo=0, hi=10),
        'open_margin': Number(lo=0, hi=10),
        'holding_effort': Number(lo=0, hi=10_000),
        'moving_speed': Number(lo=0, hi=100),
    }

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.open_width > self.closed_width:
            raise ParameterError(
                'gripper_open_width',
                self.open_width,
                f'more than gripper_closed_width ({self.closed_width:g})',
            )


class FingerGripper:
    """Turns finger JointState messages into (width 0..1, grasp status), one at a time."""

    def __init__(self, params: FingerParams = FingerParams()):
        self.params = params
        self._last: tuple[int, float] | None = None  # (stamp, opening) of the last message

    def update(self, stamp_ns: int, names, positions, efforts) -> tuple[float, int]:
        """Raises ValueError when a finger joint is missing or not finite."""
        p = self.params
        index = {n: i for i, n in enumerate(names)}
        missing = [j for j in p.joints if j not in index or index[j] >= len(positions)]
        if missing:
            raise ValueError(
                f'joint_states has no position for {", ".join(missing)} (parameter gripper_joints)'
            )
        opening = sum(float(positions[index[j]]) for j in p.joints)
        if not math.isfinite(opening):
            raise ValueError('finger joint position is not finite')
        width = min(1.0, max(0.0, 1.0 - opening / p.open_width))
        moving = False
        if self._last is not None and stamp_ns > self._last[0]:
            speed = abs(opening - self._last[1]) / ((stamp_ns - self._last[0]) * 1e-9)
            moving = speed > p.moving_speed
        self._last = (int(stamp_ns), opening)
        if moving:
            return width, MOVING
        has_effort = len(efforts) == len(names) and len(efforts) > 0
        if has_effort:
            effort = sum(abs(float(efforts[index[j]])) for j in p.joints)
            held = effort > p.holding_effort and opening > p.closed_width
        else:
            held = p.closed_width < opening < p.open_width - p.open_margin
        return width, HOLDING if held else NO_OBJECT
