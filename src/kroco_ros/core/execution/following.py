"""Following a surface by its force: the contact normal estimated from the measured force
itself (the friction along the motion taken out), and the contour controller that keeps
the taught normal force against an edge while moving along it (docs/execution.md).

Nothing here knows the object's geometry: the surface is where the force says it is.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..geometry import quat_to_matrix
from ..instances.instance import SkillInstance
from .controllers import (
    CONTACT,
    SKILL,
    Command,
    ExecutionLimits,
    Measured,
    SkillController,
    unit,
)

V_MOVE = 0.005  # [m/s] faster than this across the normal: sliding, friction along v
VEL_S = 0.02  # [s] the velocity is the motion over this long
NORMAL_MIN_N = 0.5  # [N] a weaker force gives no direction: the estimate is kept
NORMAL_GAIN = 0.05  # per sample: how fast the estimated normal follows the force (80 ms)
CONTOUR_SPEED = 0.015  # [m/s] at most along an edge (round a corner the normal turns)
CONTOUR_LEAD_M = 0.008  # the target leads the tool along the edge by at most this
SETTLE_S = 0.2
SLOW_SHARE = 0.25
CAP_SAMPLES = 5  # the force in contact is the median of this many samples (20 ms)


class VelocityEstimate:
    """The tool's velocity from its measured positions over VEL_S."""

    def __init__(self) -> None:
        self._p: deque[tuple[float, np.ndarray]] = deque()

    def update(self, m: Measured) -> np.ndarray:
        self._p.append((m.t, m.position.copy()))
        while len(self._p) > 2 and m.t - self._p[1][0] >= VEL_S:
            self._p.popleft()
        (t0, p0), (t1, p1) = self._p[0], self._p[-1]
        return (p1 - p0) / (t1 - t0) if t1 - t0 > 1e-6 else np.zeros(3)


def normal_force(f: np.ndarray, v: np.ndarray, plane: np.ndarray | None = None) -> np.ndarray:
    """The measured force with the friction along the motion taken out: its component
    along the velocity (when sliding faster than V_MOVE), and, with a `plane` normal,
    its component out of the plane the contour lies in."""
    out = np.asarray(f, dtype=float).copy()
    if plane is not None:
        out -= (out @ plane) * plane
        v = v - (v @ plane) * plane
    speed = float(np.linalg.norm(v))
    if speed > V_MOVE:
        u = v / speed
        out -= (out @ u) * u
    return out


class NormalEstimate:
    """The contact normal from the force itself, friction taken out, smoothed; it starts
    from `n0` (the taught normal) and keeps its last value while the force is weak."""

    def __init__(self, n0: np.ndarray, plane: np.ndarray | None = None):
        self.n = unit(n0)
        self.plane = plane

    def update(self, f: np.ndarray, v: np.ndarray) -> np.ndarray:
        fn = normal_force(f, v, self.plane)
        mag = float(np.linalg.norm(fn))
        if mag > NORMAL_MIN_N:
            self.n = unit((1.0 - NORMAL_GAIN) * self.n + NORMAL_GAIN * fn / mag)
        return self.n


def path_in_base(inst: SkillInstance) -> np.ndarray:
    """The taught path relative to the first contact, in the base frame."""
    if len(inst.path) < 2:
        return np.zeros((0, 3))
    return np.asarray(inst.path) @ quat_to_matrix(inst.task_orientation).T


def contour_plane(path: np.ndarray, n: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The normal of the plane a contour lies in: the path's least spread direction if it
    curves (its second spread at least a fifth of the first), else motion x normal."""
    if len(path) >= 3:
        _, sv, vt = np.linalg.svd(path - path.mean(axis=0))
        if sv[1] > 0.2 * sv[0]:
            return unit(vt[2])
    return unit(np.cross(d, n))


class Contour(SkillController):
    """Approach against the taught normal to contact; then along the edge: the force held
    along the normal estimated from the force (friction out), the target led along the
    tangent (the plane's normal x the estimated normal, signed as the taught path began),
    the height across the plane held; until the taught path's length has been gone."""

    skill = 'contour'

    def __init__(self, inst: SkillInstance, limits: ExecutionLimits | None = None):
        super().__init__(inst, limits)
        self.path = path_in_base(inst)
        seg = np.linalg.norm(np.diff(self.path, axis=0), axis=1) if len(self.path) >= 2 else []
        self.length = float(np.sum(seg))
        self.plane = contour_plane(self.path, self.n, unit(inst.motion_direction))
        far = [p for p in self.path if np.linalg.norm(p) > 0.005]
        self.first_dir = unit(far[0] - (far[0] @ self.plane) * self.plane) if far else np.zeros(3)
        span = float(inst.path_t[-1] - inst.path_t[0]) if len(inst.path_t) >= 2 else 0.0
        taught = self.length / span if span > 0 else CONTOUR_SPEED
        self.along_speed = min(taught, CONTOUR_SPEED)
        self.normal = NormalEstimate(self.n, self.plane)
        self.vel = VelocityEstimate()
        self.tangent = self.first_dir.copy()
        self.gone = 0.0  # [m] along the edge
        self.lead = 0.0
        self._last = np.zeros(3)
        self._t_last = math.nan
        self.t_end = math.nan
        self.height = 0.0
        self.samples_f: list[float] = []
        self._recent: deque[tuple[float, float]] = deque(maxlen=CAP_SAMPLES)

    def check(self) -> str:
        if not math.isfinite(self.set_force) or self.set_force <= 0:
            return 'no force'
        if self.length < 0.005 or not self.first_dir.any():
            return 'no path'
        return super().check()

    def pressing(self, m: Measured) -> float:
        """The force along the estimated normal; in contact, the median of the last
        CAP_SAMPLES (a sliding cylinder's contact gives single-sample spikes of twice
        the force in the simulator, which the set-point margin is not for)."""
        if self.phase in (CONTACT, SKILL):
            f = float((m.force - self.bias) @ self.normal.n)
            if not self._recent or self._recent[-1][0] != m.t:
                self._recent.append((m.t, f))
            return float(np.median([x for _, x in self._recent]))
        return super().pressing(m)

    def _depth_allowance(self) -> float:
        return float(np.max(np.linalg.norm(self.path, axis=1))) if len(self.path) else 0.0

    def _on_contact(self, m: Measured) -> Command:
        # The normal the taught path began with (across its first direction, on the
        # side the force pushes from): the force at contact carries the friction of
        # an approach that met the surface at a slant. Sliding corrects it.
        f = m.force - self.bias
        n0 = unit(np.cross(self.first_dir, self.plane))
        self.normal.n = n0 if n0 @ f >= 0 else -n0
        self.height = float(m.position @ self.plane)
        self._last, self._t_last = m.position.copy(), m.t
        self.tangent = self._tangent()
        return self._contact(m)

    def _tangent(self) -> np.ndarray:
        t = unit(np.cross(self.plane, self.normal.n))
        return -t if t @ self.tangent < 0 else t

    def _contact(self, m: Measured) -> Command:
        self.vel.update(m)
        f0, f1 = self.f_contact, self.set_force
        s = min((m.t - self.t_phase) / self.limits.ramp_s, 1.0)
        cmd = self._press(m, f0 + (f1 - f0) * s, 0.0)
        if s >= 1.0:
            self._enter(SKILL, m)
        return cmd

    def _press(self, m: Measured, f_ref: float, lead: float) -> Command:
        """The force f_ref along the estimated normal, the target `lead` ahead along the
        tangent, the contact's height across the plane."""
        n = self.normal.n
        f = self.pressing(m)
        dt = min(max(m.t - self._t_force, 0.0), 0.05) if math.isfinite(self._t_force) else 0.0
        self._t_force = m.t
        self._integral = float(np.clip(self._integral + (f_ref - f) * dt, -10.0, 10.0))
        self.f_cmd = max(f_ref + self.limits.force_ki * self._integral, 0.0)
        p = m.position
        target = p + lead * self.tangent
        target += (self.height - target @ self.plane) * self.plane
        return Command(target, self.q.copy(), -self.f_cmd * n, np.zeros(3))

    def _skill(self, m: Measured) -> Command:
        v = self.vel.update(m)
        # Only while sliding: standing (a stick), the static friction is in the force
        # along no measured velocity and would tilt the normal, and the tangent with it.
        vp = v - (v @ self.plane) * self.plane
        if float(np.linalg.norm(vp)) > V_MOVE:
            self.normal.update(m.force - self.bias, v)
        self.tangent = self._tangent()
        step = m.position - self._last
        step -= (step @ self.plane) * self.plane
        ahead = max(float(step @ self.tangent), 0.0)
        self.gone += ahead
        dt = m.t - self._t_last if math.isfinite(self._t_last) else 0.0
        self._last, self._t_last = m.position.copy(), m.t
        if self.gone >= self.length:
            if math.isnan(self.t_end):
                self.t_end = m.t
            if m.t - self.t_end >= SETTLE_S:
                self.approach_dir = -self.normal.n  # retreat off the surface
                return self._start_retreat(m)
            return self._press(m, self.set_force, 0.0)
        f = self.pressing(m)
        self.samples_f.append(f)
        # The target slows to SLOW_SHARE while the force is off its set-point by more than
        # a fifth (a stick, a corner taken too fast): the force control catches up.
        err = abs(f - self.set_force) / self.set_force
        speed = self.along_speed * max(SLOW_SHARE, 1.0 - max(err - 0.1, 0.0) / 0.1)
        self.lead = min(self.lead + speed * dt - ahead, CONTOUR_LEAD_M)
        self.lead = max(self.lead, 0.0)
        return self._press(m, self.set_force, self.lead)
