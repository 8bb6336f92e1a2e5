"""Motion building blocks of the scripted teacher: poses, minimum-jerk moves, phases.

A plan is a list of phases (approach in free motion, the contact interaction, retreat);
each phase maps its local time to a `Target` for the compliant robot, in the world
(table) frame. The robot converts targets into its base frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
import pybullet as pb

from kroco_ros.core.geometry import (
    axis_angle_quat,
    quat_mul,
    quat_mul_f,
    quat_to_matrix,
    rotvec_between,
    slerp,
)

from ..robot import Target

APPROACH, CONTACT, RETREAT = 'approach', 'contact', 'retreat'


def hand_down(yaw: float, tilt_axis: float = 0.0, tilt: float = 0.0) -> np.ndarray:
    """World orientation of the hand pointing down (its z axis along -z of the table),
    turned by `yaw` about the vertical and tilted by `tilt` about a horizontal axis at
    angle `tilt_axis`."""
    down = np.array(pb.getQuaternionFromEuler((np.pi, 0.0, 0.0)))
    turn = np.array(pb.getQuaternionFromEuler((0.0, 0.0, yaw)))
    axis = np.array([np.cos(tilt_axis), np.sin(tilt_axis), 0.0])
    return quat_mul(axis_angle_quat(axis, tilt), quat_mul(turn, down))


def minjerk(tau: float) -> tuple[float, float]:
    """Minimum-jerk profile s(tau) in [0, 1] and ds/dtau, for tau in [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau * tau)
    ds = 30 * tau * tau * (1 - tau) ** 2
    return s, ds


@dataclass
class Key:
    """A keyframe of the teacher's hand (world frame)."""

    position: np.ndarray
    orientation: np.ndarray
    push_dir: np.ndarray | None = None
    push_force: float = 0.0
    opening: float | None = None
    feedforward: np.ndarray | None = None

    def but(self, **kw) -> Key:
        return replace(self, **kw)


@dataclass
class Phase:
    kind: str  # APPROACH, CONTACT or RETREAT
    duration: float
    target: Callable[[float], Target]  # phase-local time -> target (world)
    # A guarded move (constant speed into or along a contact): its speed sets the impact.
    guarded: bool = False
    still: bool = False  # the hand holds its pose (a dwell)


def move(
    kind: str, a: Key, b: Key, duration: float, linear: bool = False, guarded: bool | None = None
) -> Phase:
    """From keyframe a to b: minimum-jerk (or constant-speed) position, orientation and
    force; push direction, opening and feedforward of b. A guarded move (by default the
    constant-speed ones) is one a hurried teacher still makes carefully (sim/teaching/style.py)."""
    dp = b.position - a.position
    # The same orientation turns by nothing (rotvec_between would give the rounding of
    # q q*, and a hold would not be still).
    same = np.array_equal(a.orientation, b.orientation)
    rv = np.zeros(3) if same else rotvec_between(a.orientation, b.orientation)
    T = float(duration)

    def target(t: float) -> Target:
        tau = t / T if T > 0 else 1.0
        if linear:
            s, ds = min(max(tau, 0.0), 1.0), (1.0 if tau < 1.0 else 0.0)
        else:
            s, ds = minjerk(tau)
        rate = ds / T if T > 0 else 0.0
        return Target(
            a.position + s * dp,
            slerp(a.orientation, b.orientation, s),
            dp * rate,
            rv * rate,
            b.push_dir,
            a.push_force + s * (b.push_force - a.push_force),
            b.feedforward,
            b.opening,
        )

    still = not dp.any() and not rv.any() and a.push_force == b.push_force
    return Phase(kind, T, target, guarded=linear if guarded is None else guarded, still=still)


def hold(kind: str, k: Key, duration: float) -> Phase:
    return move(kind, k, k, duration)


@dataclass
class Frame:
    """A rigid map from the frame a plan was made in to the world: a point x goes to
    `to + R (x - origin)`, vectors and orientations turn by the rotation `quat`. A press
    planned on a level table about `origin` is laid on a surface at any orientation (a
    wall, an incline) through its work point `to` (sim/teaching/teacher/pressing.py)."""

    quat: np.ndarray  # x y z w
    origin: np.ndarray  # the point of the plan's frame that goes to `to`
    to: np.ndarray

    def __post_init__(self) -> None:
        self.R = quat_to_matrix(self.quat)
        self._quat = tuple(np.asarray(self.quat, dtype=float).tolist())  # for quat_mul_f

    def point(self, p) -> np.ndarray:
        return self.to + self.R @ (np.asarray(p, dtype=float) - self.origin)

    def target(self, t: Target) -> Target:
        R = self.R
        return Target(
            self.point(t.position),
            np.array(quat_mul_f(self._quat, np.asarray(t.orientation, dtype=float).tolist())),
            R @ t.velocity,
            R @ t.angular_velocity,
            None if t.push_dir is None else R @ t.push_dir,
            t.push_force,
            None if t.feedforward is None else R @ t.feedforward,
            t.opening,
        )

    def phase(self, p: Phase) -> Phase:
        """The phase with every target mapped to the world."""
        inner = p.target
        return replace(p, target=lambda t: self.target(inner(t)))


class Tremor:
    """The small, smooth unsteadiness of a person's hand guiding the robot: a few
    sinusoids per axis (0.7-3 Hz) adding up to a few tenths of a millimetre."""

    def __init__(
        self,
        rng: np.random.Generator,
        amplitude: tuple[float, float] = (0.0002, 0.0006),
        n: int = 3,
        scale=1.0,
    ):
        self.freq = 2 * np.pi * rng.uniform(0.7, 3.0, n)
        self.amp = scale * rng.uniform(*amplitude, (n, 3)) / np.sqrt(n)
        self.phase = rng.uniform(0, 2 * np.pi, (n, 3))
        # Asked every physics step: the factors that do not depend on time, once.
        self._freq = self.freq[:, None]
        self._amp_freq = self.amp * self._freq

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        arg = self._freq * t + self.phase
        return (self.amp * np.sin(arg)).sum(axis=0), (self._amp_freq * np.cos(arg)).sum(axis=0)


class Coupling(Protocol):
    def set(self, t: float) -> None: ...

    def moment_w(self) -> np.ndarray: ...


@dataclass
class Plan:
    """A whole demonstration: phases in order, plus forces applied by script."""

    phases: list[Phase]
    # time -> [(force (world), point (world) or None for the tool centre point)]
    external: Callable[[float], list[tuple[np.ndarray, np.ndarray | None]]] | None = None
    info: dict = field(default_factory=dict)
    tremor: Tremor | None = None
    # The teacher's style (sim/teaching/style.py): real time -> plan time, and how hard.
    warp: TimeWarp | None = None
    force: Callable[[float], float] | None = None  # planned force [N] -> force pressed
    # Real time -> offset of every target (world): the hand following a part that moves.
    follow: Callable[[float], np.ndarray] | None = None
    # A coupling the hand engages and lets go (a key in its drive, sim/teaching/spindles.py KeyDrive):
    # set(real time) before every physics step; moment_w() the moment it puts on the
    # robot (world) [Nm], which no contact point carries.
    coupling: Coupling | None = None

    def __post_init__(self) -> None:
        self.ends = np.cumsum([p.duration for p in self.phases])

    @property
    def duration(self) -> float:
        """Real (demonstration) time from the first to the last target [s]."""
        return self.warp.duration if self.warp is not None else float(self.ends[-1])

    def plan_time(self, t: float) -> tuple[float, float]:
        """The plan's own time at real time t, and its rate d(plan time)/dt."""
        return (t, 1.0) if self.warp is None else self.warp(t)

    def real_time(self, tau: float) -> float:
        """The real time at which the plan reaches its own time tau."""
        return tau if self.warp is None else self.warp.real_time(tau)

    def phase_start(self, i: int) -> float:
        """Real time at which phase i begins."""
        return self.real_time(float(self.ends[i - 1]) if i > 0 else 0.0)

    def _phase_at(self, tau: float) -> tuple[int, float]:
        ends = self.ends
        i = min(int(ends.searchsorted(tau, side='right')), len(self.phases) - 1)
        start = float(ends[i - 1]) if i > 0 else 0.0
        return i, tau - start

    def phase_at(self, t: float) -> tuple[int, float]:
        """The phase at real time t, and the plan time spent in it."""
        return self._phase_at(self.plan_time(t)[0])

    def target(self, t: float) -> Target:
        tau, rate = self.plan_time(t)
        i, tl = self._phase_at(tau)
        phase = self.phases[i]
        target = phase.target(min(tl, phase.duration))
        if rate != 1.0:
            target.velocity = target.velocity * rate
            target.angular_velocity = target.angular_velocity * rate
        if self.force is not None and target.push_force > 0.0:
            target.push_force = self.force(target.push_force)
        if self.follow is not None:
            target.position = target.position + self.follow(t)
        if self.tremor is not None:
            dp, dv = self.tremor(t)
            target.position = target.position + dp
            target.velocity = target.velocity + dv
        return target

    def external_at(self, t: float) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """Forces applied by script at real time t (the person's hand)."""
        if self.external is None:
            return []
        out = self.external(self.plan_time(t)[0])
        if self.force is None:
            return out
        return [(f * self._force_ratio(f), p) for f, p in out]

    def _force_ratio(self, f: np.ndarray) -> float:
        assert self.force is not None  # asked only when the plan scales its forces
        n = float(np.linalg.norm(f))
        return 1.0 if n == 0.0 else self.force(n) / n


class TimeWarp:
    """A monotone map from real time to plan time, tabulated: dtau/dt is the teacher's
    pace in each phase, dipping where they hesitate (a slowed stretch, or a pause)."""

    def __init__(self, t: np.ndarray, tau: np.ndarray, rate: np.ndarray):
        self.t, self.tau, self.rate = t, tau, rate
        self.duration = float(t[-1])

    def __call__(self, t: float) -> tuple[float, float]:
        return float(np.interp(t, self.t, self.tau)), float(np.interp(t, self.t, self.rate))

    def real_time(self, tau: float) -> float:
        # The first real time the plan reaches tau (a pause holds tau constant).
        i = int(np.searchsorted(self.tau, tau, side='left'))
        if i <= 0:
            return float(self.t[0])
        if i >= len(self.tau):
            return self.duration
        a, b = self.tau[i - 1], self.tau[i]
        w = 0.0 if b == a else (tau - a) / (b - a)
        return float(self.t[i - 1] + w * (self.t[i] - self.t[i - 1]))
