"""The controllers of the force-controlled skills: touch, press, press and slide, push
(docs/execution.md has what each does in each phase)."""

from __future__ import annotations

import math

import numpy as np

from ..geometry import quat_to_matrix
from ..instances.instance import SkillInstance
from .controllers import (
    APPROACH,
    SKILL,
    Command,
    ExecutionLimits,
    Measured,
    SkillController,
    unit,
)

STOP_LATENCY_S = 0.02  # [s] a touch stops this long after it decides to
STOP_AHEAD_N = 0.5  # [N] and looks at most this far ahead
SETTLE_S = 0.2  # [s] a slide or a push stands this long at its path's end
PUSH_TOL_M = 0.002  # a push is done this close to its distance
PUSH_FORCE_MARGIN = 2.5  # a push fails above this x its taught force + 5 N
PUSH_EXTRA_S = 1.5  # [s] a push may go on this long after its path to reach its distance


class Touch(SkillController):
    """Approach along the taught approach (else against the normal) slowly; stop as soon
    as the force reaches the taught threshold, and retreat."""

    skill = 'touch'

    def __init__(self, inst: SkillInstance, limits: ExecutionLimits | None = None):
        super().__init__(inst, limits)
        d = unit(inst.motion_direction)
        if d.any():
            self.approach_dir = d
        elif self.n.any():
            self.approach_dir = -self.n
        self.speed = self.limits.touch_speed
        if math.isfinite(inst.threshold):
            self.contact_threshold = float(inst.threshold)

    def check(self) -> str:
        if not self.approach_dir.any():
            return 'neither contact_normal nor motion_direction'
        if not math.isfinite(self.inst.threshold) or self.inst.threshold <= 0:
            return 'no threshold'
        return ''

    def contact_reached(self, m: Measured) -> bool:
        """The force, extrapolated over the latency of a stop (at most STOP_AHEAD_N, and
        only once in contact for a few samples: an impact's first step is no trend), at
        the threshold."""
        f = self.pressing(m)
        recent = [(t, x) for t, p, x, _ in self.trace[-4:] if p == APPROACH]
        ahead = 0.0
        if len(recent) == 4 and min(x for _, x in recent) > self.limits.contact_n:
            rate = (recent[-1][1] - recent[0][1]) / max(recent[-1][0] - recent[0][0], 1e-3)
            ahead = min(max(rate * STOP_LATENCY_S, 0.0), STOP_AHEAD_N)
        return f + ahead >= self.contact_threshold

    def _on_contact(self, m: Measured) -> Command:
        return self._start_retreat(m)


class Press(SkillController):
    """Approach against the normal to contact, ramp the force to the taught level, hold it
    for the taught time, retreat."""

    skill = 'press'

    def check(self) -> str:
        if not math.isfinite(self.set_force) or self.set_force <= 0:
            return 'no force'
        return super().check()

    @property
    def hold_s(self) -> float:
        h = self.inst.hold_s
        return float(h) if math.isfinite(h) and h > 0 else self.limits.default_hold_s

    def _skill(self, m: Measured) -> Command:
        if m.t - self.t_phase >= self.hold_s:
            return self._start_retreat(m)
        return self._force_control(m, self.contact_p, self.set_force)


class _PathSkill(SkillController):
    """A skill that follows the taught path from where it touched (relative to the first
    contact, in the task frame), slowed to max_speed where it was taught faster."""

    def __init__(self, inst: SkillInstance, limits: ExecutionLimits | None = None):
        super().__init__(inst, limits)
        R = quat_to_matrix(inst.task_orientation)
        if len(inst.path) >= 2:
            self.path = inst.path @ R.T  # base frame, relative to the first contact
            self.path_t = inst.path_t - inst.path_t[0]
        elif unit(inst.motion_direction).any() and math.isfinite(inst.distance):
            span = float(inst.duration_s) if math.isfinite(inst.duration_s) else 0.0
            span = max(span, abs(inst.distance) / 0.02)
            self.path = np.outer([0.0, 1.0], unit(inst.motion_direction) * inst.distance)
            self.path_t = np.array([0.0, span])
        else:
            self.path, self.path_t = np.zeros((0, 3)), np.zeros(0)
        if len(self.path) >= 2:
            v = np.linalg.norm(np.diff(self.path, axis=0), axis=1) / np.maximum(
                np.diff(self.path_t), 1e-3
            )
            self.path_t = self.path_t * max(1.0, float(v.max()) / self.limits.max_speed)

    def check(self) -> str:
        if len(self.path) < 2:
            return 'no path (nor motion_direction and distance)'
        return super().check()

    def along_path(self, t: float) -> np.ndarray:
        """The path's offset from the contact `t` s into the skill phase."""
        return np.array([np.interp(t, self.path_t, self.path[:, i]) for i in range(3)])

    @property
    def path_end_s(self) -> float:
        return float(self.path_t[-1])


class PressAndSlide(_PathSkill):
    """Press as a press does, then slide along the taught path in the contact plane with
    the taught normal force (force control along the normal, motion across it)."""

    skill = 'press_and_slide'

    def check(self) -> str:
        if not math.isfinite(self.set_force) or self.set_force <= 0:
            return 'no force'
        return super().check()

    def _skill(self, m: Measured) -> Command:
        t = m.t - self.t_phase
        if t >= self.path_end_s + SETTLE_S:
            return self._start_retreat(m)
        off = self.along_path(t)
        off = off - (off @ self.n) * self.n  # in the contact plane: the force sets the rest
        return self._force_control(m, self.contact_p + off, self.set_force)


class Push(_PathSkill):
    """Approach the object's face against the normal to contact, then move along the taught
    path from there in position control, the taught pushing force fed forward along the
    motion; an object that does not give (the force beyond the margin) fails it."""

    skill = 'push'

    def __init__(self, inst: SkillInstance, limits: ExecutionLimits | None = None):
        super().__init__(inst, limits)
        self.d = unit(inst.motion_direction)
        if math.isfinite(self.set_force) and self.set_force > 0:
            self.contact_threshold = min(self.limits.contact_n, max(1.0, 0.5 * self.set_force))

    def _depth_allowance(self) -> float:
        return float(np.max(np.abs(self.path @ self.approach_dir))) if len(self.path) else 0.0

    def force_cap(self) -> float:
        """An object may be harder to push than taught (another ground, heavier): the
        cap is wider than a press's, still under max_force_n."""
        return PUSH_FORCE_MARGIN * self.set_force + 5.0

    def _on_contact(self, m: Measured) -> Command:
        self._enter(SKILL, m)
        return self._skill(m)

    def _skill(self, m: Measured) -> Command:
        t = m.t - self.t_phase
        end = self.path_end_s
        if t >= end + SETTLE_S:
            # On until the tool has gone the taught distance (the object's friction holds
            # it back against the spring), at most PUSH_EXTRA_S.
            gone = float((m.position - self.contact_p) @ self.d)
            want = float(self.path[-1] @ self.d)
            if gone >= want - PUSH_TOL_M or t >= end + PUSH_EXTRA_S:
                return self._start_retreat(m)
        f = self.set_force if math.isfinite(self.set_force) else 0.0
        ramp = min(t / self.limits.ramp_s, 1.0)
        return Command(
            self.contact_p + self.along_path(t), self.q.copy(), ramp * f * self.d, np.zeros(3)
        )


from .following import Contour  # noqa: E402  (they build on the classes above)
from .handing import HandOver  # noqa: E402
from .inserting import Insert  # noqa: E402
from .turning import Turn  # noqa: E402

CONTROLLERS: dict[str, type[SkillController]] = {
    'touch': Touch,
    'press': Press,
    'press_and_slide': PressAndSlide,
    'push': Push,
    'contour': Contour,
    'insert': Insert,
    'hand_over': HandOver,
    'turn': Turn,
}
assert all(c.skill == k for k, c in CONTROLLERS.items())


def make_controller(inst: SkillInstance, limits: ExecutionLimits | None = None):
    """The controller of `inst`'s skill. ValueError for a skill with none yet."""
    cls = CONTROLLERS.get(inst.skill)
    if cls is None:
        raise ValueError(
            f'no controller for {inst.skill} yet (there are: {", ".join(CONTROLLERS)})'
        )
    return cls(inst, limits)
