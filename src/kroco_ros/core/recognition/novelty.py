"""How unlike the training windows a window is: the skill model's novelty (`Novelty`).

The SVM's probabilities answer which known skill a window is most like; they sum to 1
also for a skill the model was never shown. Novelty answers whether the window is like
any known skill at all: per skill and per feature, how far the window lies outside the
range of that skill's training windows, against how far the skill's own windows lie
outside the range of the others (docs/recognition.md "Unfamiliar windows: novelty").
A window with novelty above UNFAMILIAR_ABOVE is unfamiliar: the classifier asks the
teacher.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: A window whose novelty is above this is unfamiliar (SkillLabel.unfamiliar).
UNFAMILIAR_ABOVE = 1.0
#: The quantile of the training windows' own (leave-one-out) excess at novelty 1.
NOVELTY_QUANTILE = 0.98
#: The narrowest a skill's range of a feature is taken to be, in the scaled space (the
#: feature's whole training range is 1): a feature a skill holds constant (a gripper
#: that stays shut) would otherwise make any small difference infinitely unfamiliar.
NOVELTY_MIN_WIDTH = 0.02


class Novelty:
    """How unlike the training windows a window is, in the model's scaled feature space
    (every feature min-max scaled to [0, 1] over the training windows, as the SVM sees it).

    For each known skill c and feature f, the range [lo_cf, hi_cf] its training windows
    span and its width w_cf (at least `min_width`). How far x lies outside skill c, summed
    over the features in units of c's own spread of each:

        e_c(x) = sum over f of max(0, lo_cf - x_f, x_f - hi_cf) / w_cf.

    The same measure of every training window of c against the range of the others of c
    (leave-one-out, in units of the same widths) gives t_c, its `quantile` (the 98th
    percentile), at least 0.1. Then

        novelty(x) = min over skills c of e_c(x) / t_c:

    0 inside some skill's ranges, 1 as far out as that skill's 2 % least typical
    windows were from the rest, above 1 unlike every known skill. Per feature and per
    skill, because an unknown skill usually differs from its nearest known one in a few
    features only (a hand-over is a press that wanders; an insert a press that goes down
    a hole): a distance over all 30 features dilutes those few in the many that agree,
    while a range keeps each (docs/recognition.md: measured against the k-nearest-neighbour
    distance this replaced). A skill with one training window (just added by a correction)
    gets the median t of the others; when no skill has two windows, novelty is 0.

    X: the scaled training rows (n, 33); y: their class ids; names: the skill of each
    class id in sorted order (what `describe` reports the thresholds under).
    """

    def __init__(
        self,
        X: np.ndarray,
        y: np.ndarray,
        names: Sequence[str],
        quantile: float = NOVELTY_QUANTILE,
        min_width: float = NOVELTY_MIN_WIDTH,
    ):
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y)
        self.quantile, self.names = float(quantile), list(names)
        lo, hi, per_skill = [], [], []  # each skill's range and leave-one-out threshold
        for c in np.unique(y):
            Xc = np.sort(X[y == c], axis=0)  # each feature sorted on its own
            lo.append(Xc[0])
            hi.append(Xc[-1])
            if len(Xc) < 2:
                per_skill.append(np.nan)
                continue
            w = np.maximum(Xc[-1] - Xc[0], min_width)
            # Leave-one-out: a window that is a range's end is measured against the next.
            win = X[y == c]
            lo_i = np.where(win == Xc[0], Xc[1], Xc[0])
            hi_i = np.where(win == Xc[-1], Xc[-2], Xc[-1])
            loo = (np.maximum(np.maximum(lo_i - win, win - hi_i), 0.0) / w).sum(axis=1)
            per_skill.append(float(np.quantile(loo, quantile)))
        t = np.array(per_skill)
        if not np.isfinite(t).any():
            self.lo = None
            return
        # A quantile of 0 (all but the few most extreme windows inside the others' ranges):
        # no lower than a tenth of one spread, so a hair outside is not unfamiliar.
        t = np.where(np.isfinite(t), t, np.nanmedian(t))
        self.t = np.maximum(t, 0.1)
        self.lo, self.hi = np.array(lo), np.array(hi)
        self.width = np.maximum(self.hi - self.lo, min_width)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """The novelty (n,) of the scaled feature rows X (n, 33)."""
        X = np.asarray(X, dtype=np.float64)
        if self.lo is None:
            return np.zeros(len(X))
        out = np.maximum(self.lo[None] - X[:, None], X[:, None] - self.hi[None])  # (n, c, f)
        e = (np.maximum(out, 0.0) / self.width[None]).sum(axis=2)
        return (e / self.t[None]).min(axis=1)

    def describe(self) -> dict:
        """What a model file records of the measure (its metadata's `novelty`): for the
        reader only, since loading fits the measure again on the file's windows."""
        return {
            'space': 'features min-max scaled over the training windows',
            'measure': "sum over features of the excess beyond the skill's range / its width",
            'quantile': self.quantile,
            'min_width': NOVELTY_MIN_WIDTH,
            'unfamiliar_above': UNFAMILIAR_ABOVE,
            'per_skill_loo_quantile': {
                n: float(t) for n, t in zip(self.names, getattr(self, 't', []))
            },
        }
