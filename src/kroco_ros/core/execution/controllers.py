"""One controller per skill: a small state machine (approach, contact, skill, retreat) with
guarded moves, on top of a Cartesian impedance controller (docs/execution.md).

A controller knows only what a real robot would: its skill instance, the measured wrench
and the measured pose (`Measured`). Each step it returns a `Command` in the terms of the
command interface (docs/contract.md "Commanding the arm"): a target pose for the impedance
spring and a target wrench the robot exerts on top of it, in the base frame. Force
control along a direction: the target follows the tool along it and the wrench sets the
force (with an integral on the measured force error).

The approach starts where the controller is started (the program's free motion ends
`clearance_m` off the taught contact) and goes along the approach direction until the
force rises above the contact threshold, wherever the surface now is, at most
`search_m` (a moved object is found this way). The measured force is tared over the
first `tare_s` (a wrist sensor's bias). Limits: the force (`max_force_n`, and a skill's
own set-point times `force_margin`), the speed, and the time (the instance's
`time_limit_s`, else `default_time_limit_s`); a controller that hits one fails: it
holds the pose the tool is at with no wrench, as an abort does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..instances.instance import SkillInstance

APPROACH, CONTACT, SKILL, RETREAT = 'approach', 'contact', 'skill', 'retreat'
DONE, FAILED, ABORTED = 'done', 'failed', 'aborted'
ENDED = (DONE, FAILED, ABORTED)
MOVED_M = 0.05  # an object may have moved this far: its search's time comes on top


@dataclass(frozen=True)
class ExecutionLimits:
    """Limits and defaults of the executor (docs/execution.md)."""

    max_force_n: float = 35.0  # any measured force above this: fail at once
    force_margin: float = 1.6  # a skill's force above margin x its set-point + 3 N: fail
    approach_speed: float = 0.01  # [m/s] guarded approach of the force skills
    touch_speed: float = 0.005  # [m/s] a touch's guarded approach (its impact: about 1 N)
    max_speed: float = 0.10  # [m/s] free motions and retreats; a taught path is slowed to it
    contact_n: float = 2.0  # [N] contact: the tared force against the approach above this
    search_m: float = 0.12  # the guarded approach gives up after this far
    clearance_m: float = 0.06  # the approach starts and the retreat ends this far off (a
    # program's moves end there: more than an object moved by 5 cm)
    tare_s: float = 0.1  # the force is tared over this long, standing still, at the start
    ramp_s: float = 0.4  # the force set-point ramps up over this long after contact
    force_ki: float = 5.0  # [1/s] integral gain on the force error
    default_hold_s: float = 1.0  # a press's hold when the instance does not give it
    default_time_limit_s: float = 30.0
    max_depth_m: float = 0.03  # in contact, the tool going this far past the contact: fail


@dataclass(frozen=True)
class Measured:
    """What the robot measures: time [s], the tool centre point's pose (base frame) and
    the wrench the environment exerts on the robot (base frame), as `wrench` reads."""

    t: float
    position: np.ndarray
    orientation: np.ndarray
    force: np.ndarray
    torque: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gripper_width: float = math.nan


@dataclass(frozen=True)
class Command:
    """A target pose and the wrench the robot exerts on top of the spring (base frame);
    `opening` a finger width (0 open .. 1 closed) or None (no gripper command)."""

    position: np.ndarray
    orientation: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    opening: float | None = None


def unit(v) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(a))
    return a / n if n > 1e-9 else np.zeros(3)


def hold(m: Measured) -> Command:
    """Stay where the tool is, with no wrench."""
    return Command(m.position.copy(), m.orientation.copy(), np.zeros(3), np.zeros(3))


class SkillController:
    """The state machine every skill shares; a skill fills in `contact_force` (the force
    to hold after contact), `_skill_target` (the skill phase) and the approach."""

    skill = ''

    def __init__(self, inst: SkillInstance, limits: ExecutionLimits | None = None):
        self.inst = inst
        self.limits = lim = limits or ExecutionLimits()
        self.phase = APPROACH
        self.reason = ''
        self.n = unit(inst.contact_normal)
        self.approach_dir = -self.n
        self.speed = lim.approach_speed
        self.contact_threshold = lim.contact_n
        self.set_force = float(inst.force) if math.isfinite(inst.force) else math.nan
        limit = inst.time_limit_s
        self.time_limit = limit if math.isfinite(limit) and limit > 0 else lim.default_time_limit_s
        self.t0 = math.nan
        self.t_phase = math.nan
        self.start_p = np.zeros(3)
        self.q = np.array([0.0, 0.0, 0.0, 1.0])
        self.bias = np.zeros(3)
        self.torque_bias = np.zeros(3)  # the moment's, tared as the force's
        self._tare: list[np.ndarray] = []
        self._tare_m: list[np.ndarray] = []
        self.contact_p = np.zeros(3)
        self.target = np.zeros(3)
        self.f_cmd = self.f_contact = 0.0
        self._integral = 0.0
        self._t_force = math.nan  # the last force-control step's time
        self.peak = 0.0  # the largest tared force magnitude measured
        self.trace: list[tuple[float, str, float, float]] = []  # t, phase, force, set-point

    # ------------------------------------------------------------------ helpers
    def check(self) -> str:
        """Why this instance cannot be executed ('' if it can)."""
        if not self.n.any():
            return 'no contact_normal'
        return ''

    def pressing(self, m: Measured) -> float:
        """The tared force the environment opposes to the approach [N]."""
        return float(-(m.force - self.bias) @ self.approach_dir)

    def _enter(self, phase: str, m: Measured) -> None:
        self.phase, self.t_phase = phase, m.t

    def fail(self, why: str, m: Measured) -> Command:
        self.phase, self.reason = FAILED, why
        return hold(m)

    def abort(self, why: str) -> None:
        if self.phase not in ENDED:
            self.phase, self.reason = ABORTED, why

    def _force_control(self, m: Measured, lateral: np.ndarray, f_ref: float) -> Command:
        """Force `f_ref` along the approach, the position across it at `lateral`."""
        a = self.approach_dir
        f = self.pressing(m)
        dt = min(max(m.t - self._t_force, 0.0), 0.05) if math.isfinite(self._t_force) else 0.0
        self._t_force = m.t
        self._integral = float(np.clip(self._integral + (f_ref - f) * dt, -10.0, 10.0))
        self.f_cmd = max(f_ref + self.limits.force_ki * self._integral, 0.0)
        along = float((m.position - lateral) @ a)
        target = lateral + along * a
        return Command(target, self.q.copy(), self.f_cmd * a, np.zeros(3))

    # ------------------------------------------------------------------ the machine
    def step(self, m: Measured) -> Command:
        if self.phase in ENDED:
            return hold(m)
        if math.isnan(self.t0):
            why = self.check()
            if why:
                return self.fail(f'cannot execute {self.inst.skill}: {why}', m)
            self.t0 = self.t_phase = m.t
            self.start_p, self.q = m.position.copy(), m.orientation.copy()
            self.target = self.start_p.copy()
        lim = self.limits
        f_tared = float(np.linalg.norm(m.force - self.bias)) if not self._tare_open(m) else 0.0
        self.peak = max(self.peak, f_tared)
        f_along = self.pressing(m)
        self.trace.append((m.t, self.phase, f_along, self.f_cmd))
        if f_tared > lim.max_force_n:
            return self.fail(f'force {f_tared:.1f} N above max_force_n {lim.max_force_n:g}', m)
        if math.isfinite(self.set_force) and self.phase == SKILL:
            cap = self.force_cap()
            if f_along > cap:
                return self.fail(f'force {f_along:.1f} N above {cap:.1f} N (set-point margin)', m)
        # The instance's limit covers the search for a moved object and the skill; the
        # approach from the program's clearance comes on top.
        allowance = lim.tare_s + (lim.clearance_m + MOVED_M) / self.speed + self.time_allowance()
        if m.t - self.t0 > self.time_limit + allowance:
            return self.fail(f'time limit {self.time_limit:.1f} s in phase {self.phase}', m)
        if self.phase == APPROACH:
            return self._approach(m)
        if self.phase in (CONTACT, SKILL):
            depth = float((m.position - self.contact_p) @ self.approach_dir)
            if depth > lim.max_depth_m + self._depth_allowance():
                return self.fail(f'{depth * 1000:.0f} mm past the contact: lost the surface', m)
            return self._contact(m) if self.phase == CONTACT else self._skill(m)
        return self._retreat(m)

    def _depth_allowance(self) -> float:
        return 0.0

    def time_allowance(self) -> float:
        """A skill's own search beyond the guarded approach [s] (an insert's probes)."""
        return 0.0

    def force_cap(self) -> float:
        """In the skill phase, a force against the approach above this fails."""
        return self.limits.force_margin * self.set_force + 3.0

    def _tare_open(self, m: Measured) -> bool:
        """Tare the bias over the first tare_s (standing still); True while it does."""
        if self.phase != APPROACH or m.t - self.t0 > self.limits.tare_s:
            return False
        self._tare.append(m.force.copy())
        self.bias = np.mean(self._tare, axis=0)
        self._tare_m.append(np.asarray(m.torque, dtype=float).copy())
        self.torque_bias = np.mean(self._tare_m, axis=0)
        return True

    def _approach(self, m: Measured) -> Command:
        lim = self.limits
        if m.t - self.t0 <= lim.tare_s:
            return Command(self.start_p.copy(), self.q.copy(), np.zeros(3), np.zeros(3))
        if self.contact_reached(m):
            self.contact_p = m.position.copy()
            self.f_contact = self.f_cmd = max(self.pressing(m), 0.0)
            self._enter(CONTACT, m)
            return self._on_contact(m)
        travelled = float((m.position - self.start_p) @ self.approach_dir)
        if travelled > lim.search_m:
            return self.fail(f'no contact within search_m {lim.search_m:g} m', m)
        s = self.speed * (m.t - self.t0 - lim.tare_s)
        self.target = self.start_p + s * self.approach_dir
        return Command(self.target.copy(), self.q.copy(), np.zeros(3), np.zeros(3))

    def contact_reached(self, m: Measured) -> bool:
        return self.pressing(m) > self.contact_threshold

    def _on_contact(self, m: Measured) -> Command:
        return self._contact(m)

    def _contact(self, m: Measured) -> Command:
        """Ramp the force to the set-point, the contact point held across the approach."""
        f0, f1 = self.f_contact, self.set_force
        s = min((m.t - self.t_phase) / self.limits.ramp_s, 1.0)
        cmd = self._force_control(m, self.contact_p, f0 + (f1 - f0) * s)
        if s >= 1.0:
            self._enter(SKILL, m)
        return cmd

    def _skill(self, m: Measured) -> Command:
        raise NotImplementedError

    def _start_retreat(self, m: Measured) -> Command:
        self._enter(RETREAT, m)
        self.start_p = m.position.copy()
        self.target = m.position - self.approach_dir * self.limits.clearance_m
        return self._retreat(m)

    def _retreat(self, m: Measured) -> Command:
        """Back along the approach by clearance_m, no wrench, at max_speed."""
        d = self.target - self.start_p
        s = min(
            self.limits.max_speed * (m.t - self.t_phase) / max(float(np.linalg.norm(d)), 1e-9), 1.0
        )
        if s >= 1.0 and np.linalg.norm(m.position - self.target) < 0.003:
            self.phase = DONE
        return Command(self.start_p + s * d, self.q.copy(), np.zeros(3), np.zeros(3))

    def phase_forces(self, phase: str, settle_s: float = 0.0) -> np.ndarray:
        """The measured forces against the approach in `phase`, `settle_s` after it began."""
        rows = [(t, f) for t, p, f, _ in self.trace if p == phase]
        if not rows:
            return np.zeros(0)
        t_in = rows[0][0] + settle_s
        return np.array([f for t, f in rows if t >= t_in])
