"""Turn with a grasp: find the handle where it moved by grasping for it, then rotate the
hand about the taught turn axis until the measured rotation is the taught angle, let go,
lift (docs/execution.md).

Phases: approach (the fingers opened; down to the taught grasp height, a guarded move),
contact (the fingers close with the position compliant across the axis, so that they
centre on the handle), skill (the turn: the orientation target rotated about the axis,
no spring on the position, so that the handle's spindle sets the path the hand goes;
until the hand's measured rotation about the axis reaches the taught angle), retreat
(the fingers open, the hand lifted along the axis).

Grasping for the handle: the fingers closed on nothing (their width within
`EMPTY_WIDTH` of closed), or the descent met something above the grasp height (a finger
on the handle), is a miss: open, lift back to the start height, and try the next point
of a grid across the axis (`GRID`), nearest first. A real gripper reports the same: its
width, and the force on the wrist. The position across the axis is the only unknown:
the object is taken to stand where it was (its height, a table's), as an object resting
on the table does.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import axis_angle_quat, quat_mul, rotvec_between
from ..instances.instance import SkillInstance
from .controllers import (
    DONE,
    RETREAT,
    SKILL,
    Command,
    ExecutionLimits,
    Measured,
    SkillController,
    unit,
)

OPEN, CLOSED = 0.0, 1.0  # the gripper's command widths
OPEN_S = 0.8  # [s] the fingers are given this long to open
CLOSE_S = 0.9  # [s] and to close on the handle
EMPTY_WIDTH = 0.03  # closed within this of fully closed: nothing in the fingers
DOWN_SPEED = 0.04  # [m/s] the guarded descent to the grasp height
UP_SPEED = 0.06  # [m/s] lifting after a miss
BLOCKED_N = 3.0  # [N] a force against the descent above the grasp height: a miss
TURN_SPEED = 0.4  # [rad/s]
ANGLE_TOL = 0.01  # the turn stops within this fraction of the taught angle
HOLD_S = 0.3  # [s] the turned handle is held this long before letting go
GRID = sorted(
    ((x, y) for x in (-0.04, -0.02, 0.0, 0.02, 0.04) for y in (-0.045, -0.015, 0.015, 0.045)),
    key=lambda p: (p[0] ** 2 + p[1] ** 2, p),
)
GRID = [(0.0, 0.0)] + GRID  # where it was taught first
GRASP_TRY_S = 4.5  # [s] about one try


class Turn(SkillController):
    skill = 'turn'

    def __init__(self, inst: SkillInstance, limits: ExecutionLimits | None = None):
        super().__init__(inst, limits)
        self.axis = unit(inst.rotation_axis)
        self.angle = float(inst.angle)
        # Down the axis, whichever way it points (a grasp from above).
        self.approach_dir = self.axis.copy() if self.axis[2] < 0 else -self.axis
        e = np.eye(3)[int(np.argmin(np.abs(self.axis)))]
        self.u = unit(np.cross(self.axis, e))
        self.w = np.cross(self.axis, self.u)
        self.grasp_p = np.asarray(inst.task_position, dtype=float)
        self.tries = 0
        self.sub = 'open'
        self.t_sub = math.nan
        self.over = np.zeros(3)  # above the point being tried
        self.target = np.zeros(3)
        self.q_grasp = np.array([0.0, 0.0, 0.0, 1.0])
        self.turned = 0.0  # [rad] measured, about the axis
        self.t_turned = math.nan
        self._t_prev = math.nan  # the last approach step's time (the sample rate's own)

    def check(self) -> str:
        if not self.axis.any():
            return 'no rotation_axis'
        if not math.isfinite(self.angle) or self.angle <= 0:
            return 'no angle'
        return ''

    def pressing(self, m: Measured) -> float:
        return float(-(m.force - self.bias) @ self.approach_dir)

    def force_cap(self) -> float:
        return math.inf  # no force set-point: max_force_n holds

    def time_allowance(self) -> float:
        return len(GRID) * GRASP_TRY_S

    def _depth_allowance(self) -> float:
        return math.inf  # the hand goes where the handle's spindle takes it

    def _cmd(self, p, q, opening) -> Command:
        return Command(
            np.asarray(p, float).copy(),
            np.asarray(q, float).copy(),
            np.zeros(3),
            np.zeros(3),
            opening,
        )

    def _sub(self, name: str, m: Measured) -> None:
        self.sub, self.t_sub = name, m.t

    # ------------------------------------------------------------ grasping for it
    def _approach(self, m: Measured) -> Command:
        if m.t - self.t0 <= self.limits.tare_s:
            return self._cmd(self.start_p, self.q, OPEN)
        if math.isnan(self.t_sub):
            self.over = self.start_p.copy()
            self.target = self.start_p.copy()
            self._sub('open', m)
        dt = min(max(m.t - self._t_prev, 0.0), 0.05) if math.isfinite(self._t_prev) else 0.0
        self._t_prev = m.t
        height = float((self.start_p - self.grasp_p) @ -self.approach_dir)
        if self.sub == 'open':
            if m.t - self.t_sub >= OPEN_S:
                self._sub('across', m)
            return self._cmd(self.target, self.q, OPEN)
        if self.sub == 'across':  # at the start height, over the next point
            gap = self.over - self.target
            d = float(np.linalg.norm(gap))
            step = self.limits.max_speed * 0.5 * dt
            self.target = self.over.copy() if d <= step else self.target + gap / d * step
            if d <= step and np.linalg.norm(m.position - self.over) < 0.003:
                self._sub('down', m)
            return self._cmd(self.target, self.q, OPEN)
        if self.sub == 'down':
            below = float((self.target - self.over) @ self.approach_dir)
            if self.pressing(m) > BLOCKED_N:
                return self._miss(m)
            if below < height:
                self.target = self.target + self.approach_dir * min(DOWN_SPEED * dt, height - below)
            elif np.linalg.norm(m.position - self.target) < 0.002:
                self._sub('close', m)
            elif m.t - self.t_sub > height / DOWN_SPEED + 1.0:
                return self._miss(m)  # held up short of the grasp height: on something
            return self._cmd(self.target, self.q, OPEN)
        if self.sub == 'close':  # compliant across the axis: the fingers centre on it
            lateral = m.position - (m.position @ self.approach_dir) * self.approach_dir
            along = (self.target @ self.approach_dir) * self.approach_dir
            if m.t - self.t_sub >= CLOSE_S:
                if math.isfinite(m.gripper_width) and m.gripper_width > 1.0 - EMPTY_WIDTH:
                    return self._miss(m)
                self.contact_p = m.position.copy()
                self.q_grasp = m.orientation.copy()
                self._enter(SKILL, m)
                return self._skill(m)
            return self._cmd(lateral + along, self.q, CLOSED)
        if self.sub == 'up':  # back to the start height, fingers open, then across
            d = float((m.position - self.over) @ self.approach_dir)
            self.target = self.target - self.approach_dir * min(UP_SPEED * dt, max(d, 0.0))
            if d < 0.003:
                return self._next(m)
            return self._cmd(self.target, self.q, OPEN)
        return self._cmd(self.target, self.q, OPEN)

    def _miss(self, m: Measured) -> Command:
        self.target = m.position.copy()
        lateral = m.position - ((m.position - self.over) @ self.approach_dir) * self.approach_dir
        self.over = lateral
        self._sub('up', m)
        return self._cmd(self.target, self.q, OPEN)

    def _next(self, m: Measured) -> Command:
        self.tries += 1
        if self.tries >= len(GRID):
            return self.fail(f'no handle grasped at {len(GRID)} points', m)
        x, y = GRID[self.tries]
        self.over = self.start_p + x * self.u + y * self.w
        self._sub('open', m)
        return self._cmd(self.target, self.q, OPEN)

    # ------------------------------------------------------------ the turn
    def _measured_turn(self, m: Measured) -> float:
        return float(rotvec_between(self.q_grasp, m.orientation) @ self.axis)

    def _skill(self, m: Measured) -> Command:
        self.turned = self._measured_turn(m)
        t = m.t - self.t_phase
        lateral = m.position  # no spring on the position: the spindle leads the hand
        if self.turned >= self.angle * (1.0 - ANGLE_TOL) or not math.isnan(self.t_turned):
            if math.isnan(self.t_turned):
                self.t_turned = m.t
                self.q_end = m.orientation.copy()
            if m.t - self.t_turned >= HOLD_S:
                self._enter(RETREAT, m)
                self.start_p = m.position.copy()
                return self._retreat(m)
            return self._cmd(lateral, self.q_end, CLOSED)
        # The orientation target leads the measured rotation (the spring turns it against
        # the spindle's friction), at most TURN_SPEED ahead of where it started.
        commanded = min(TURN_SPEED * t, self.angle * 1.2)
        q = quat_mul(axis_angle_quat(self.axis, commanded), self.q_grasp)
        return self._cmd(lateral, q, CLOSED)

    def _retreat(self, m: Measured) -> Command:
        """Open the fingers, then lift along the axis by clearance_m."""
        t = m.t - self.t_phase
        if t < OPEN_S:
            return self._cmd(self.start_p, self.q_end, OPEN)
        s = min(self.limits.max_speed * 0.5 * (t - OPEN_S) / self.limits.clearance_m, 1.0)
        target = self.start_p - self.approach_dir * self.limits.clearance_m * s
        if s >= 1.0 and np.linalg.norm(m.position - target) < 0.003:
            self.phase = DONE
        return self._cmd(target, self.q_end, OPEN)
