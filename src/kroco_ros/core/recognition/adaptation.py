"""A memory of the teacher's corrections, consulted before the SVM (issue 19, item 3).

One corrected window among 800 training windows barely moves an SVM retrained on both:
the teacher corrects a window and the next one like it is labelled wrong again. The
memory instead keeps each corrected window's Table I features in the model's scaled
space, and a window whose nearest known example is a corrected one (nearer than any
training window, and within `reach` of it) takes that correction's skill; every other
window keeps the model's label. So windows like a corrected one get its skill, and
windows unlike every correction are labelled exactly as before.

`reach` bounds how far a correction speaks: in units of the training windows' own
nearest-neighbour distance within their skill (its median), a correction does not claim
windows farther from it than `reach` of those.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .model import SkillModel

#: How far a correction speaks, in training nearest-neighbour distances (see module doc).
DEFAULT_REACH = 3.0


class CorrectionMemory:
    def __init__(self, model: SkillModel, reach: float = DEFAULT_REACH):
        self.model = model
        self.reach = float(reach)
        s = model.scaler_
        self._scale, self._min = np.asarray(s.scale_), np.asarray(s.min_)
        self._train = self._scaled(model.training_features_)
        self._unit = _median_nn_within_skill(self._train, model.training_skills_)
        self.rows = np.empty((0, self._train.shape[1]))
        self.skills: list[str] = []

    def _scaled(self, X) -> np.ndarray:
        return np.asarray(X, dtype=np.float64) * self._scale + self._min

    def add(self, X, skills: Sequence[str]) -> None:
        """Remember corrected windows: their features (k, 30) and the skills they are."""
        self.rows = np.vstack([self.rows, self._scaled(np.atleast_2d(X))])
        self.skills += [str(s) for s in skills]

    def label(self, X) -> list[str]:
        """The skill of each feature row (n, 33): a correction's where it is the nearest
        known example within reach, else the model's."""
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        out = [str(s) for s in self.model.predict(X)]
        if not self.skills:
            return out
        x = self._scaled(X)
        d_corr = _distances(x, self.rows)
        k = np.argmin(d_corr, axis=1)
        near = d_corr[np.arange(len(x)), k]
        d_train = _distances(x, self._train).min(axis=1)
        take = (near < d_train) & (near <= self.reach * self._unit)
        for i in np.flatnonzero(take):
            out[i] = self.skills[int(k[i])]
        return out


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d2 = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    return np.sqrt(np.maximum(d2, 0.0))


def _median_nn_within_skill(X: np.ndarray, skills: Sequence[str]) -> float:
    s = np.asarray(skills)
    nn = []
    for skill in np.unique(s):
        A = X[s == skill]
        if len(A) < 2:
            continue
        d = _distances(A, A)
        np.fill_diagonal(d, np.inf)
        nn.append(d.min(axis=1))
    return float(np.median(np.concatenate(nn))) if nn else 1.0
