"""When a label is a question (issue 19 item 4): the confidence under which the teaching
console and `kroco watch` ask the teacher instead of telling, chosen once by `kroco train`
on groups held out whole, never on the windows the model was fitted on.

The training windows are split by group (an environment: every window of one goes to the
same fold) into GROUP_FOLDS folds; a model fitted on the other folds labels each held-out
window, as a teacher in an environment the model never saw would meet it. A label is asked
when its confidence is below the threshold: the highest that asks at most ASK_RIGHT_SHARE
of the right held-out labels. The record `kroco train` keeps with it says what that
threshold catches of the wrong held-out labels and asks of the right ones, and the same
with the unfamiliar flag (novelty above 1) added. On the shipped data the flag, measured
so, asks as many right labels as the confidence does but catches half as many wrong ones
(docs/recognition.md), so the question follows the confidence alone and the flag stays a
mark beside it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: Folds of whole groups the held-out labels come from.
GROUP_FOLDS = 5
#: At most this share of the right labels may be asked.
ASK_RIGHT_SHARE = 0.10


def group_folds(groups: Sequence[str], n: int = GROUP_FOLDS) -> list[np.ndarray]:
    """Indices of the test windows of each fold: whole groups, the largest first, each to
    the fold that holds fewest windows so far (deterministic)."""
    g = np.asarray(groups)
    names, counts = np.unique(g, return_counts=True)
    folds: list[list[str]] = [[] for _ in range(min(n, len(names)))]
    sizes = [0] * len(folds)
    for i in np.lexsort((names, -counts)):
        k = int(np.argmin(sizes))
        folds[k].append(str(names[i]))
        sizes[k] += int(counts[i])
    return [np.flatnonzero(np.isin(g, f)) for f in folds]


def held_out_labels(Z, skills, groups, C: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, confidence, unfamiliar) of each window, labelled by a model fitted without
    its group's fold."""
    from .model import SkillModel

    y = np.asarray(skills)
    right = np.zeros(len(y), bool)
    confidence = np.zeros(len(y))
    unfamiliar = np.zeros(len(y), bool)
    for te in group_folds(groups):
        tr = np.setdiff1d(np.arange(len(y)), te)
        m = SkillModel(C=C).fit(Z[tr], y[tr].tolist())
        p = m.predict_proba(Z[te])
        right[te] = m.classes_[np.argmax(p, axis=1)] == y[te]
        confidence[te] = p.max(axis=1)
        unfamiliar[te] = m.novelty(Z[te]) > 1.0
    return right, confidence, unfamiliar


def ask_threshold(right, confidence, unfamiliar, right_share: float = ASK_RIGHT_SHARE) -> dict:
    """The highest confidence threshold that asks at most `right_share` of the right
    labels, with what it catches and asks, alone and with the unfamiliar flag."""
    right, conf, flag = (np.asarray(a) for a in (right, confidence, unfamiliar))
    ranked = np.sort(conf[right])
    budget = int(np.floor(right_share * len(ranked)))
    # Asking below t asks the right labels with confidence < t: at most `budget` of them.
    t = float(ranked[budget]) if budget < len(ranked) else 1.0

    def shares(asked: np.ndarray) -> dict:
        return {
            'wrong_caught': float(asked[~right].mean()) if (~right).any() else None,
            'right_asked': float(asked[right].mean()) if right.any() else None,
        }

    return {
        'ask_below': t,
        'held_out': f'{GROUP_FOLDS} folds of whole environments',
        'right_share_allowed': right_share,
        **shares(conf < t),
        'with_unfamiliar_flag': shares((conf < t) | flag),
        'held_out_accuracy': float(right.mean()),
        'n_windows': int(len(right)),
    }
