"""What the classifier (classifier.py) says about a window, and what it remembers of one
to be judged."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..samples import Samples


@dataclass(frozen=True)
class Label:
    window_id: int
    skill: str
    confidence: float
    skills: tuple[str, ...]
    probabilities: np.ndarray
    model_version: int
    novelty: float
    unfamiliar: bool

    def candidates(self, n: int = 3) -> list[tuple[str, float]]:
        """The n most probable skills with their probabilities, best first."""
        order = np.argsort(-self.probabilities)[:n]
        return [(self.skills[i], float(self.probabilities[i])) for i in order]


@dataclass(frozen=True)
class Remembered:
    window: Samples
    features: np.ndarray
    skill: str
    model_version: int
