"""Early recognition (issue 22): what a contact window so far is, while it is still open.

A model of its own, trained on prefixes of the training windows: each window cut at
PREFIX_FRACTIONS of its duration and after PREFIX_SECONDS from its start (those shorter
than it), each prefix labelled with its window's skill. Its probabilities are then
calibrated on prefixes (the same Platt fit as the final model's, on these rows), so a
provisional label's confidence says how little a short prefix tells; its novelty is
measured against prefixes too. The final label of a closed window stays the final
model's: the prefix model never changes it.

A teacher's correction is cut into the same prefixes once, when it is stored
(`prefix_rows`, kept beside it in the corrections store: store_prefixes.py), and a
retraining stacks those rows, with the teacher's skill, under the training prefixes
(`with_rows`) without reading a window back; the new prefix model is fitted after the
final model is in use (prefix_refit.py), the one before labelling open windows till then
(`standby`).

`progress` says how far into a typical window of the provisional skill the contact is:
its duration so far over the median training window duration of that skill.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..samples import Samples
from .features import N_FEATURES, extract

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
    """(features (n, N_FEATURES), skills) of every measurable prefix of every window."""
    Z, out = [], []
    for w, s in zip(windows, skills):
        rows = prefix_rows(w)
        Z.append(rows)
        out += [s] * len(rows)
    return (np.vstack(Z) if Z else np.empty((0, N_FEATURES))), out


def prefix_rows(window: Samples) -> np.ndarray:
    """The features (k, N_FEATURES) of the window's measurable training prefixes (k may
    be 0: a window too short for any)."""
    Z = []
    for p in prefixes(window):
        try:
            Z.append(extract(p))
        except ValueError:  # too short to measure on the 50 Hz grid
            continue
    return np.array(Z) if Z else np.empty((0, N_FEATURES))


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

    features: np.ndarray  # (n, N_FEATURES)
    skills: list[str]
    typical_duration_s: dict[str, float]
    fitted: Any = field(default=None, compare=False, repr=False)  # a SkillModel
    # The prefix model that labels until this one is fitted (a retraining's: the one
    # labelling before it), or the model file's Prefixes while theirs is being fitted
    # (at start); let go once `fitted` is set.
    standby: Any = field(default=None, compare=False, repr=False)

    @classmethod
    def of(cls, windows: Sequence[Samples], skills: Sequence[str]) -> Prefixes:
        Z, s = prefix_training_set(windows, skills)
        return cls(Z, s, typical_durations(windows, skills))

    def with_rows(self, features: np.ndarray, skills: Sequence[str], standby: Any) -> Prefixes:
        """These prefixes and more rows (the teacher's corrections' prefixes, each with the
        skill the teacher gave), unfitted, `standby` labelling till they are; this object,
        fitted model and all, when there is no row to add."""
        if not len(skills):
            return self
        return Prefixes(
            np.vstack([self.features, np.asarray(features, dtype=np.float64)]),
            self.skills + list(skills),
            dict(self.typical_duration_s),
            standby=standby,
        )

    def current(self) -> Any:
        """The prefix model labelling now: the fitted one, else the standby (None: none
        yet). Read standby first: a fit sets `fitted` before it lets the standby go."""
        standby = self.standby
        fitted = self.fitted
        if fitted is not None:
            return fitted
        return standby.fitted if isinstance(standby, Prefixes) else standby

    def progress(self, skill: str, duration_s: float) -> float:
        """How far into a typical window of `skill` a contact of `duration_s` is."""
        typical = self.typical_duration_s.get(skill, 0.0)
        return float(duration_s / typical) if typical > 0 else 0.0
