"""Random motion of the strategy joints: the baseline the paper compares the policy with."""

from __future__ import annotations

import numpy as np

from .scene import BallBoxSample
from .spec import BallBoxSpec


class RandomMotion:
    """The paper's baseline: random motions of the strategy joints, a new random velocity
    every 0.2-1 s, within the same limits."""

    def __init__(self, spec: BallBoxSpec, rng: np.random.Generator):
        self.spec, self.rng = spec, rng
        self.v = np.zeros(7)
        self.until = 0.0

    def __call__(self, sample: BallBoxSample) -> np.ndarray:
        if sample.t >= self.until:
            self.v = np.zeros(7)
            js = list(self.spec.strategy_joints)
            self.v[js] = self.rng.uniform(-0.5, 0.5, len(js))
            self.until = sample.t + self.rng.uniform(0.2, 1.0)
        return self.v
