"""The SVM of the skill model: `PlattSVC`, its Pipeline, and the choice of C (Sec. IV-D).

`PlattSVC` is an RBF SVM (scikit-learn's SVC, libsvm) with probabilities: its out-of-fold
one-vs-one decision values from 5 calibration folds are what the Platt sigmoids of
calibration.py are fitted to, the way SVC(probability=True) fitted them inside libsvm
before scikit-learn 1.9 deprecated that option. `make_pipeline` puts the min-max scaling
to [0, 1] in front of it. `choose_c` picks C by cross-validation, scored by the model's
own labelling rule. Every fit is deterministic (fixed folds and seed), and the fits of one
training run are independent jobs on FIT_THREADS threads; the folds' decision values are
evaluated in numpy (fast_svm.RbfOvo).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from functools import partial

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from .calibration import couple, ovo_pairs, pair_probabilities, platt_sigmoids
from .fast_svm import RbfOvo

#: C values tried by 5-fold cross-validation; the paper found C = 100.
C_GRID: tuple[float, ...] = (1.0, 10.0, 100.0, 1000.0)
DEFAULT_C = 100.0
#: The seed of every shuffled split (calibration folds, C search, evaluation folds): the
#: same rows give the same folds, so the same model.
RANDOM_STATE = 0
#: Folds of the cross-validation whose out-of-fold decision values calibrate the SVM.
CALIBRATION_FOLDS = 5
#: Threads the SVM fits of one training run on: the calibration folds and the final fit
#: are independent (libsvm releases the GIL while it fits).
FIT_THREADS = 2


@contextmanager
def quiet_small_folds():
    """Silence scikit-learn's warning that a skill has fewer windows than folds: a fold of
    the calibration CV may hold fewer (a skill the teacher just added with one correction),
    and that is handled, not an error."""
    with warnings.catch_warnings():
        warnings.filterwarnings('ignore', category=UserWarning, message='.*least populated.*')
        yield


def _ovo_decision(
    svm, X: np.ndarray, classes: np.ndarray, fit_rows: np.ndarray | None = None
) -> np.ndarray:
    """One-vs-one decision values (n, k(k-1)/2) over all `classes`, positive for the first
    class of each pair, from an SVC trained on some of them (a calibration fold may lack a
    skill). A pair the fold could not train gets libsvm's convention: +1 if only its first
    class was present, -1 if only the second, 0 if neither. With `fit_rows` (the rows the
    SVC was fitted on), evaluated by `RbfOvo` (equal to libsvm's to rounding, a tenth of
    its time for hundreds of rows)."""
    k = len(classes)
    ii, jj = ovo_pairs(k)
    out = np.zeros((len(X), len(ii)))
    known = {int(c): n for n, c in enumerate(svm.classes_)}
    if len(known) >= 2:
        if fit_rows is not None:
            d = RbfOvo(svm, fit_rows).decision(X)
        else:
            d = svm.decision_function(X)
            if len(known) == 2:  # scikit-learn's binary decision is positive for classes_[1]
                d = -d[:, None]
        fi, fj = ovo_pairs(len(known))
        col = {(int(a), int(b)): n for n, (a, b) in enumerate(zip(fi, fj))}
    for p, (i, j) in enumerate(zip(ii.tolist(), jj.tolist())):
        a, b = known.get(int(classes[i])), known.get(int(classes[j]))
        if a is not None and b is not None and len(known) >= 2:
            out[:, p] = d[:, col[(a, b)]]
        else:
            out[:, p] = 1.0 if a is not None else (-1.0 if b is not None else 0.0)
    return out


def _calibration_folds(y: np.ndarray, folds: int = CALIBRATION_FOLDS) -> list:
    from sklearn.model_selection import KFold, StratifiedKFold

    n = min(folds, len(y))
    try:
        with quiet_small_folds():
            return list(StratifiedKFold(n, shuffle=True, random_state=RANDOM_STATE).split(y, y))
    except ValueError:  # fewer windows of every skill than folds
        return list(KFold(n, shuffle=True, random_state=RANDOM_STATE).split(y))


def _svc(C: float, gamma):
    from sklearn.svm import SVC

    return SVC(kernel='rbf', C=C, gamma=gamma, decision_function_shape='ovo')


def _fold_jobs(X, y, C, gamma, folds, out: np.ndarray) -> list[Callable[[], None]]:
    """One job per fold: fit an SVM on the fold's training rows and write the decision
    values of its held-out rows into their rows of `out`. The jobs share nothing else, so
    they can run in any order and on any thread with the same result."""
    classes = np.unique(y)

    def fold(tr, te):
        if len(np.unique(y[tr])) >= 2:
            X_tr = X[tr]
            svm = _svc(C, gamma).fit(X_tr, y[tr])
            out[te] = _ovo_decision(svm, X[te], classes, fit_rows=X_tr)
        else:  # one skill left in this fold's training rows: libsvm's +-1 convention
            only = np.flatnonzero(classes == y[tr][0])[0] if len(tr) else -1
            ii, jj = ovo_pairs(len(classes))
            out[te] = np.where(ii == only, 1.0, np.where(jj == only, -1.0, 0.0))

    return [partial(fold, tr, te) for tr, te in folds]


def _run(jobs: Sequence[Callable[[], object]]) -> None:
    """Run independent jobs on FIT_THREADS threads (libsvm releases the GIL while it
    fits, so two fits use two cores); an exception in any job is raised here."""
    if FIT_THREADS <= 1 or len(jobs) <= 1:
        for job in jobs:
            job()
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(FIT_THREADS, thread_name_prefix='kroco-fit') as pool:
        for f in [pool.submit(job) for job in jobs]:
            f.result()


class PlattSVC(ClassifierMixin, BaseEstimator):
    """RBF SVM with Platt-scaled, pairwise-coupled probabilities: what SVC(probability=True)
    computed inside libsvm, fitted here in the open because scikit-learn 1.9 deprecates that
    option (a later release removes it).

    fit: one-vs-one decision values of every training window from CALIBRATION_FOLDS-fold CV
    (stratified where every skill allows it, fixed seed), one Platt sigmoid per pair of
    skills on them (Lin, Lin and Weng 2007), and the SVM itself on all windows; the six
    fits are independent and run on FIT_THREADS threads, the folds' decision values in
    numpy (`RbfOvo`, equal to libsvm's to rounding). `oof_decision`: those decision values
    when they are known already (the C search computed them), so only the final SVM is
    fitted. predict_proba: the SVM's one-vs-one decision values, the sigmoids, and pairwise
    coupling (Wu, Lin and Weng 2004). Deterministic: the same rows give the same model. A scikit-learn classifier (fit, predict, predict_proba,
    decision_function, classes_, get_params), so it sits in a Pipeline.
    """

    def __init__(self, C: float = DEFAULT_C, gamma: str | float = 'scale'):
        self.C = C
        self.gamma = gamma

    def fit(self, X, y, oof_decision: np.ndarray | None = None) -> PlattSVC:
        X, y = np.asarray(X, dtype=np.float64), np.asarray(y)
        self.classes_ = np.unique(y)
        if len(self.classes_) < 2:
            raise ValueError('a classifier needs windows of at least 2 skills')
        fitted: dict[str, object] = {}  # the final SVM, set by its job
        # The final SVM on all rows first (the longest job), then the calibration folds.
        jobs: list[Callable[[], object]] = [
            lambda: fitted.setdefault('svm', _svc(self.C, self.gamma).fit(X, y))
        ]
        dec = oof_decision
        if dec is None:
            k = len(self.classes_)
            dec = np.zeros((len(y), k * (k - 1) // 2))
            jobs += _fold_jobs(X, y, self.C, self.gamma, _calibration_folds(y), dec)
        _run(jobs)
        self.A_, self.B_ = platt_sigmoids(dec, y)
        self.svm_ = fitted['svm']
        return self

    def decision_function(self, X) -> np.ndarray:
        """One-vs-one decision values (n, pairs), positive for the first skill of a pair."""
        return _ovo_decision(self.svm_, np.asarray(X, dtype=np.float64), self.classes_)

    def predict_proba(self, X) -> np.ndarray:
        r = pair_probabilities(self.decision_function(X), self.A_, self.B_)
        return couple(r, len(self.classes_))

    def predict(self, X) -> np.ndarray:
        """The most probable skill: the label always agrees with the probabilities."""
        return self.classes_[np.argmax(self.predict_proba(X), axis=1)]


def make_pipeline(
    C: float = DEFAULT_C,
    gamma: str | float = 'scale',
    with_features: bool = False,
):
    """MinMaxScaler to [0, 1] -> PlattSVC (RBF SVM with calibrated probabilities).

    With `with_features`, the Table I extractor is the first step, so the Pipeline takes raw
    windows (for cross-validating on windows directly).
    """
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import MinMaxScaler

    steps = [
        ('scale', MinMaxScaler(feature_range=(0.0, 1.0))),
        ('svm', PlattSVC(C=C, gamma=gamma)),
    ]
    if with_features:
        from .features import FeatureExtractor

        steps.insert(0, ('features', FeatureExtractor()))
    return Pipeline(steps)


def choose_c(
    Z: np.ndarray, y: np.ndarray, grid: Sequence[float] = C_GRID, folds: int = 5
) -> tuple[float, dict[float, float]]:
    """C by stratified k-fold cross-validation over `grid` (Sec. IV-D). Returns
    (C, {C: mean accuracy}); ties go to the C closest to the paper's 100. Too few windows
    per skill for k folds: the paper's C = 100 and no scores.

    Accuracy is scored by the model's own labelling rule, the most probable class after
    Platt scaling: on small training sets the probabilities can disagree badly with the
    SVM's votes at small C, so a search on votes alone would pick a C the labels then
    suffer from. One CV per C serves twice: its out-of-fold decision values are what the
    Platt sigmoids are fitted to, and the coupled probabilities of those same values are
    scored (the sigmoids, two numbers per pair of skills, saw the scored values; the SVMs
    did not). The features are min-max scaled over all rows first, as in the final model.
    """
    C, scores, _ = c_search(Z, y, grid, folds)
    return C, scores


def c_search(Z, y, grid, folds):
    """choose_c, also returning the chosen C's out-of-fold decision values when its folds
    are the calibration folds, so the final model reuses them instead of a 5-fold refit
    (the same numbers a re-fit computes: same scaling, same folds)."""
    from sklearn.preprocessing import MinMaxScaler

    counts = np.unique(y, return_counts=True)[1]
    k = int(min(folds, counts.min())) if len(counts) > 1 else 0
    if k < 2:
        return DEFAULT_C, {}, None
    X = MinMaxScaler().fit_transform(Z)
    cv = _calibration_folds(y, k)
    classes = np.unique(y)
    scores, decs = {}, {}
    pairs = len(classes) * (len(classes) - 1) // 2
    for c in grid:
        decs[float(c)] = np.zeros((len(y), pairs))
    # Every fold of every C in one pool: 20 independent fits keep both threads busy.
    _run([job for c in grid for job in _fold_jobs(X, y, c, 'scale', cv, decs[float(c)])])
    for c in grid:
        dec = decs[float(c)]
        A, B = platt_sigmoids(dec, y)
        pred = classes[np.argmax(couple(pair_probabilities(dec, A, B), len(classes)), axis=1)]
        scores[float(c)] = float((pred == y).mean())
    best = max(scores.values())
    C = min(
        (c for c, s in scores.items() if s >= best - 1e-12),
        key=lambda c: abs(np.log10(c / DEFAULT_C)),
    )
    return C, scores, decs[C] if k == CALIBRATION_FOLDS else None
