"""Early recognition (issue 22): what a contact window so far is, while it is still open.

A model of its own, trained on prefixes of the training windows: each window cut at
PREFIX_FRACTIONS of its duration and after PREFIX_SECONDS from its start (those shorter
than it), each prefix labelled with its window's skill. Its probabilities are then
calibrated on prefixes (the same Platt fit as the final model's, on these rows), so a
provisional label's confidence says how little a short prefix tells; its novelty is
measured against prefixes too. The final label of a closed window stays the final
model's: the prefix model never changes it.

`progress` says how far into a typical window of the provisional skill the contact is:
its duration so far over the median training window duration of that skill.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..samples import Samples
from .features import extract

#: Where each training window is cut: fractions of its duration, and seconds from its start.
PREFIX_FRACTIONS = (0.25, 0.5, 0.75)
PREFIX_SECONDS = (0.25, 0.5, 1.0)


def prefix(window: Samples, seconds: float) -> Samples:
    """The samples of `window` up to `seconds` after its first."""
    n = int(np.searchsorted(window.t, window.t[0] + seconds, side='right'))
    return window.slice(0, n)


def prefixes(window: Samples) -> list[Samples]:
    """The window's training prefixes (PREFIX_FRACTIONS, then PREFIX_SECONDS shorter
    than the window), each of at least two samples."""
    d = window.duration
    cuts = [f * d for f in PREFIX_FRACTIONS] + [s for s in PREFIX_SECONDS if s < d]
    out = [prefix(window, c) for c in cuts]
    return [p for p in out if len(p) >= 2 and p.duration > 0]


def prefix_training_set(
    windows: Sequence[Samples], skills: Sequence[str]
) -> tuple[np.ndarray, list[str]]:
    """(features (n, 33), skills) of every measurable prefix of every window."""
    Z, out = [], []
    for w, s in zip(windows, skills):
        for p in prefixes(w):
            try:
                Z.append(extract(p))
            except ValueError:  # too short to measure on the 50 Hz grid
                continue
            out.append(s)
    return (np.array(Z) if Z else np.empty((0, 30))), out


def typical_durations(windows: Sequence[Samples], skills: Sequence[str]) -> dict[str, float]:
    """The median duration [s] of the windows of each skill."""
    by: dict[str, list[float]] = {}
    for w, s in zip(windows, skills):
        by.setdefault(s, []).append(w.duration)
    return {s: float(np.median(d)) for s, d in sorted(by.items())}


@dataclass
class Prefixes:
    """What a model file keeps for early recognition: the prefixes' features and skills,
    and the typical duration of each skill; and the model fitted on them, once it is
    (SkillModel.prefix_model), shared by every model retrained from the same file."""

    features: np.ndarray  # (n, 33)
    skills: list[str]
    typical_duration_s: dict[str, float]
    fitted: Any = field(default=None, compare=False, repr=False)  # a SkillModel

    @classmethod
    def of(cls, windows: Sequence[Samples], skills: Sequence[str]) -> Prefixes:
        Z, s = prefix_training_set(windows, skills)
        return cls(Z, s, typical_durations(windows, skills))

    def progress(self, skill: str, duration_s: float) -> float:
        """How far into a typical window of `skill` a contact of `duration_s` is."""
        typical = self.typical_duration_s.get(skill, 0.0)
        return float(duration_s / typical) if typical > 0 else 0.0
