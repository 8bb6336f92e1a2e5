"""The scripted teacher of the ball-in-box task, and its demonstrations."""

from __future__ import annotations

import numpy as np

from .runs import Run, run
from .scene import BallBoxSample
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
