"""The scripted teacher of the ball-in-box task, and its demonstrations."""

from __future__ import annotations

import numpy as np

from kroco_ros.core.geometry import quat_to_matrix_f
from kroco_ros.core.policy.force_policy import Conditioning, ConditionStream

from .runs import Run, run
from .scene import R_HAND_BOX, BallBoxSample
from .spec import BallBoxSpec


class Teacher:
    """The paper's strategy (its footnote 1): take the ball to the wall next to the hole
    (+y), then roll it along that wall to the hole (+x), by tilting the box with
    panda_joint6 (toward +y) and panda_joint7 (toward +x), watching the ball as the
    paper's teacher watched the scene. Each demonstration draws its own tilt angles,
    gain and reaction delay, so demonstrations differ as a person's do."""

    def __init__(self, spec: BallBoxSpec, rng: np.random.Generator):
        self.spec = spec
        self.tilt_wall = rng.uniform(0.16, 0.24)  # [rad] toward the wall next to the hole
        self.tilt_hole = rng.uniform(0.16, 0.24)  # [rad] along it to the hole
        self.gain = rng.uniform(2.5, 4.0)  # [1/s]
        self.v_max = rng.uniform(0.35, 0.5)  # [rad/s]
        self.delay = max(1, round(rng.uniform(0.05, 0.15) * spec.sample_hz))
        self.seen: list[np.ndarray] = []
        self.at_wall = False

    def command(self, sample: BallBoxSample, home: np.ndarray) -> np.ndarray:
        s = self.spec
        self.seen.append(sample.ball)
        ball = self.seen[max(0, len(self.seen) - self.delay)]  # what the teacher reacts to
        wall_y = s.free_half[1]
        if not self.at_wall and ball[1] > wall_y - 0.004:
            self.at_wall = True
        elif self.at_wall and ball[1] < wall_y - 0.02:
            self.at_wall = False  # it rolled off the wall: back to phase one
        j6, j7 = s.strategy_joints
        target = np.zeros(7)
        if self.at_wall:
            target[j6], target[j7] = 0.5 * self.tilt_wall, self.tilt_hole
        else:
            target[j6], target[j7] = self.tilt_wall, 0.0
        tilt = sample.joint_position - home
        v = np.zeros(7)
        for j in (j6, j7):
            v[j] = np.clip(self.gain * (target[j] - tilt[j]), -self.v_max, self.v_max)
        return v


def demonstrate(spec: BallBoxSpec, start_xy, seed: int = 0, **kwargs) -> Run:
    """One demonstration by the scripted teacher."""
    teacher = Teacher(spec, np.random.default_rng([seed, 1]))
    home = np.array(spec.home)
    return run(spec, start_xy, lambda s: teacher.command(s, home), seed=seed, **kwargs)


def felt_ball(conditioned, pose, spec: BallBoxSpec) -> np.ndarray | None:
    """Where the ball is in the box (x, y, box frame [m]) as the conditioned wrench says:
    with the box's weight, inertia and the sensor bias removed, what is left is the ball's
    pull on the box, so its moment about the sensor over its force gives the ball's
    horizontal offset from the sensor, and the box floor its height. None while the ball
    pulls too little to be felt (in the air, or out)."""
    f, m = np.asarray(conditioned[:3], float), np.asarray(conditioned[3:], float)
    fz = f[2]
    if fz > -0.4 * spec.ball_mass * 9.81:
        return None
    Rh = quat_to_matrix_f(pose[3:])
    R = Rh @ R_HAND_BOX  # box axes in the base frame
    e = Rh @ spec.box_com  # the box centre from the sensor
    # The moment about the box centre (m = d x (0, 0, fz) there): the ball's horizontal
    # offset from the centre, which a wrong force scales little, unlike the long lever
    # from the sensor.
    mc = m - np.cross(e, f)
    d = np.array([-mc[1] / fz, mc[0] / fz, 0.0])
    z0 = -spec.inner[2] / 2 + spec.ball_radius  # the ball's centre height over the bottom
    # Its height: the point on the floor plane (box z = z0) above or below that offset.
    d[2] = (z0 - R[0, 2] * d[0] - R[1, 2] * d[1]) / R[2, 2]
    return (R.T @ d)[:2]


class FeltTeacher:
    """The scripted teacher of the `walls` task, who acts on what a person holding the box
    would feel: the conditioned wrench (`Conditioning.stream`, the very channel the
    policy learns from and `kroco-conditioner` publishes), never the ball's true position.

    It holds the box still for a moment to feel where the ball rests (the ramp takes it to
    the hole's wall), then tilts the box toward that wall, to keep the ball pressed to it
    (a rolling ball flies over the hole otherwise), and along it toward the wall's middle,
    where the hole is. The direction along the wall
    is chosen once, from the side the ball is felt on. Per demonstration: tilt angles, gain,
    top speed and reaction delay, as `Teacher`."""

    def __init__(self, spec: BallBoxSpec, conditioning: Conditioning, rng: np.random.Generator):
        self.spec, self.conditioning = spec, conditioning
        self.tilt_along = rng.uniform(0.18, 0.26)  # [rad] along the wall, to the hole
        self.tilt_press = rng.uniform(0.2, 0.26)  # [rad] toward the wall
        self.gain = rng.uniform(2.5, 4.0)  # [1/s]
        self.v_max = rng.uniform(0.35, 0.5)  # [rad/s]
        self.delay = max(1, round(rng.uniform(0.05, 0.15) * spec.sample_hz))
        self.feel_time = 0.15  # [s] held still first, to feel where the ball rests
        self.felt: list[np.ndarray | None] = []
        self.wall: tuple[int, float] | None = None  # (box axis, sign) of the felt wall
        self.along = 0.0  # the sign of the tilt along the wall, once chosen
        self.stream: ConditionStream | None = None  # made by start, at the run's start

    def start(self, tare, orientation) -> None:
        self.stream = self.conditioning.stream(tare, orientation)

    def __call__(self, sample: BallBoxSample) -> np.ndarray:
        assert self.stream is not None, 'start() the teacher first'
        pose = np.concatenate([sample.position, sample.orientation])
        c = self.stream(sample.t, np.concatenate([sample.force, sample.torque]), pose)
        self.felt.append(felt_ball(c, pose, self.spec))
        b = self.felt[max(0, len(self.felt) - self.delay)]  # what the teacher reacts to
        if b is not None and sample.t >= self.feel_time:  # the filter has settled
            self._decide(b / self.spec.free_half)
        j_of = (self.spec.strategy_joints[1], self.spec.strategy_joints[0])  # +x: j7, +y: j6
        target = np.zeros(7)
        if self.wall is not None:
            a, sign = self.wall
            target[j_of[a]] = sign * self.tilt_press
            target[j_of[1 - a]] = self.along * self.tilt_along
        tilt = sample.joint_position - np.array(self.spec.home)
        v = np.zeros(7)
        for j in j_of:
            v[j] = np.clip(self.gain * (target[j] - tilt[j]), -self.v_max, self.v_max)
        return v

    def _decide(self, q: np.ndarray) -> None:
        """The wall and the direction along it, from the felt place `q` (fractions)."""
        if self.wall is None:
            a = int(np.argmax(np.abs(q)))
            if abs(q[a]) > 0.75:
                self.wall, self.along = (a, float(np.sign(q[a]))), 0.0
        elif abs(q[self.wall[0]]) < 0.5:
            self.wall = None  # it left the wall: feel again
            return
        if self.wall is not None and self.along == 0.0 and abs(q[1 - self.wall[0]]) > 0.2:
            self.along = -float(np.sign(q[1 - self.wall[0]]))


def demonstrate_felt(
    spec: BallBoxSpec, start_xy, conditioning: Conditioning, seed: int = 0, **kw
) -> Run:
    """One demonstration of the `walls` task by the felt-wrench teacher."""
    teacher = FeltTeacher(spec, conditioning, np.random.default_rng([seed, 1]))
    return run(spec, start_xy, teacher, seed=seed, **kw)
