"""The skill model: Table I features -> min-max scaling to [0, 1] -> RBF SVM (paper Sec. IV-D).

A model file is an .npz archive without pickles: the training feature matrix, the skill of
every training window and a JSON metadata record (skills, feature names, format version,
hyper-parameters, what it was trained on, model_version). Loading re-fits the Pipeline on
those arrays, deterministically (fixed folds of the Platt calibration), in well under a
second for a few hundred windows. So a file does not depend on scikit-learn's pickle
format, and retraining on the teacher's corrections is just re-fitting on more rows.

Probabilities: Platt sigmoids fitted here (`PlattSVC`), not SVC(probability=True), which
scikit-learn 1.9 deprecates. Novelty: distance to the nearest training windows against
their own spread (`Novelty`); a window above 1 is unfamiliar.

Prediction of one window goes through a numpy evaluation of the fitted SVM (RBF kernel,
one-vs-one decision values, Platt sigmoids, pairwise coupling) so that a label costs tens
of microseconds rather than scikit-learn's per-call overhead; it is checked against the
Pipeline's own `predict_proba` at fit time and the Pipeline is used if they disagree.
"""

from __future__ import annotations

import io
import json
import os
import warnings
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from ..samples import Samples
from ..skills import SKILLS, UnknownSkillError, skill_id
from .features import FEATURE_NAMES, FEATURES_VERSION, N_FEATURES, RESAMPLE_HZ, extract

FORMAT = 'kroco_ros skill model'
FORMAT_VERSION = 2
#: Older format versions this kroco_ros still reads. A file holds the training features and
#: skills, and loading re-fits the model on them, so a version 1 file (probabilities from
#: libsvm's internal Platt scaling) loads and gets this version's calibration and novelty.
READS_FORMAT_VERSIONS = (1, 2)
#: C values tried by 5-fold cross-validation; the paper found C = 100.
C_GRID: tuple[float, ...] = (1.0, 10.0, 100.0, 1000.0)
DEFAULT_C = 100.0
RANDOM_STATE = 0
#: Folds of the cross-validation whose out-of-fold decision values calibrate the SVM.
CALIBRATION_FOLDS = 5
#: Threads the SVM fits of one training run on: the calibration folds and the final fit
#: are independent (libsvm releases the GIL while it fits).
FIT_THREADS = 2


class ModelError(Exception):
    """A model file that cannot be used: missing, corrupt or incompatible (one clear line)."""


def default_model_path() -> Path:
    """The shipped default model (in the package's data/ folder)."""
    return Path(__file__).resolve().parents[2] / 'data' / 'default_model.npz'


@contextmanager
def _quiet():
    # A fold of the calibration CV may hold fewer windows of a skill than folds (a skill
    # the teacher just added with one correction); that is handled, not an error.
    with warnings.catch_warnings():
        warnings.filterwarnings('ignore', category=UserWarning, message='.*least populated.*')
        yield


def _pairs(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Class index pairs (i, j), i < j, in libsvm's one-vs-one order."""
    ii, jj = np.triu_indices(k, 1)
    return ii, jj


def _ovo_decision(
    svm, X: np.ndarray, classes: np.ndarray, fit_rows: np.ndarray | None = None
) -> np.ndarray:
    """One-vs-one decision values (n, k(k-1)/2) over all `classes`, positive for the first
    class of each pair, from an SVC trained on some of them (a calibration fold may lack a
    skill). A pair the fold could not train gets libsvm's convention: +1 if only its first
    class was present, -1 if only the second, 0 if neither. With `fit_rows` (the rows the
    SVC was fitted on), evaluated by `_RbfOvo` (equal to libsvm's to rounding, a tenth of
    its time for hundreds of rows)."""
    k = len(classes)
    ii, jj = _pairs(k)
    out = np.zeros((len(X), len(ii)))
    known = {int(c): n for n, c in enumerate(svm.classes_)}
    if len(known) >= 2:
        if fit_rows is not None:
            d = _RbfOvo(svm, fit_rows).decision(X)
        else:
            d = svm.decision_function(X)
            if len(known) == 2:  # scikit-learn's binary decision is positive for classes_[1]
                d = -d[:, None]
        fi, fj = _pairs(len(known))
        col = {(int(a), int(b)): n for n, (a, b) in enumerate(zip(fi, fj))}
    for p, (i, j) in enumerate(zip(ii.tolist(), jj.tolist())):
        a, b = known.get(int(classes[i])), known.get(int(classes[j]))
        if a is not None and b is not None and len(known) >= 2:
            out[:, p] = d[:, col[(a, b)]]
        else:
            out[:, p] = 1.0 if a is not None else (-1.0 if b is not None else 0.0)
    return out


def _platt_fit(dec: np.ndarray, positive: np.ndarray) -> tuple[float, float]:
    """Platt's sigmoid P(positive | d) = 1 / (1 + exp(A d + B)) fitted to out-of-fold
    decision values: the regularised targets and the Newton method with backtracking of
    Lin, Lin and Weng (2007), "A note on Platt's probabilistic outputs for support vector
    machines", Algorithm 1 (libsvm's sigmoid_train, which SVC(probability=True) ran)."""
    prior1 = float(positive.sum())
    prior0 = float(len(positive) - prior1)
    t = np.where(positive, (prior1 + 1.0) / (prior1 + 2.0), 1.0 / (prior0 + 2.0))
    A, B = 0.0, float(np.log((prior0 + 1.0) / (prior1 + 1.0)))

    def loss(A, B):
        f = dec * A + B
        return float(
            np.sum(
                np.where(f >= 0, t * f + np.log1p(np.exp(-f)), (t - 1.0) * f + np.log1p(np.exp(f)))
            )
        )

    fval = loss(A, B)
    for _ in range(100):
        f = dec * A + B
        e = np.exp(-np.abs(f))
        p = np.where(f >= 0, e / (1.0 + e), 1.0 / (1.0 + e))  # 1 / (1 + exp(f))
        q = 1.0 - p
        d2 = p * q
        h11 = 1e-12 + float(dec * dec @ d2)
        h22 = 1e-12 + float(d2.sum())
        h21 = float(dec @ d2)
        d1 = t - p
        g1, g2 = float(dec @ d1), float(d1.sum())
        if abs(g1) < 1e-5 and abs(g2) < 1e-5:
            break
        det = h11 * h22 - h21 * h21
        dA = -(h22 * g1 - h21 * g2) / det
        dB = -(-h21 * g1 + h11 * g2) / det
        gd = g1 * dA + g2 * dB
        step = 1.0
        while step >= 1e-10:
            nA, nB = A + step * dA, B + step * dB
            nf = loss(nA, nB)
            if nf < fval + 1e-4 * step * gd:
                A, B, fval = nA, nB, nf
                break
            step /= 2.0
        else:
            break  # line search failed: keep the last good sigmoid
    return A, B


def _couple(r: np.ndarray, k: int) -> np.ndarray:
    """Class probabilities (n, k) from pairwise ones r (n, pairs), r[:, p] = P(i | i or j):
    Wu, Lin and Weng (2004), method 2, min p'Qp subject to sum p = 1, solved exactly as
    its (k+1) x (k+1) linear system (libsvm iterates towards the same optimum)."""
    ii, jj = _pairs(k)
    n = len(r)
    R = np.zeros((n, k, k))
    R[:, ii, jj] = r  # R[i, j]: P(i | i or j)
    R[:, jj, ii] = 1.0 - r
    # Q[t, t] = sum_{j != t} R[j, t]^2, Q[t, j] = -R[j, t] R[t, j].
    M = np.ones((n, k + 1, k + 1))
    M[:, :k, :k] = -np.transpose(R, (0, 2, 1)) * R
    d = np.arange(k)
    M[:, d, d] = (R * R).sum(axis=1)
    M[:, k, k] = 0.0
    rhs = np.zeros((n, k + 1, 1))
    rhs[:, k, 0] = 1.0
    p = np.clip(np.linalg.solve(M, rhs)[:, :k, 0], 0.0, None)
    return p / p.sum(axis=1, keepdims=True)


def _sigmoid(dec: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    return np.clip(1.0 / (1.0 + np.exp(A * dec + B)), 1e-7, 1.0 - 1e-7)


def _calibration_folds(y: np.ndarray, folds: int = CALIBRATION_FOLDS) -> list:
    from sklearn.model_selection import KFold, StratifiedKFold

    n = min(folds, len(y))
    try:
        with _quiet():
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
            ii, jj = _pairs(len(classes))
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


def out_of_fold_decision(
    X: np.ndarray, y: np.ndarray, C: float, gamma='scale', folds: list | None = None
) -> np.ndarray:
    """Decision values (n, pairs) of every row from an SVM that did not see it: the data
    Platt's sigmoids are fitted to (libsvm fits them the same way, on 5-fold CV)."""
    k = len(np.unique(y))
    out = np.zeros((len(y), k * (k - 1) // 2))
    _run(_fold_jobs(X, y, C, gamma, folds if folds is not None else _calibration_folds(y), out))
    return out


def platt_sigmoids(dec: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Platt (A, B) of every one-vs-one pair, on the rows of its two skills."""
    classes = np.unique(y)
    ii, jj = _pairs(len(classes))
    A, B = np.zeros(len(ii)), np.zeros(len(ii))
    for p, (i, j) in enumerate(zip(ii.tolist(), jj.tolist())):
        rows = (y == classes[i]) | (y == classes[j])
        A[p], B[p] = _platt_fit(dec[rows, p], y[rows] == classes[i])
    return A, B


class PlattSVC(ClassifierMixin, BaseEstimator):
    """RBF SVM with Platt-scaled, pairwise-coupled probabilities: what SVC(probability=True)
    computed inside libsvm, fitted here in the open because scikit-learn 1.9 deprecates that
    option (a later release removes it).

    fit: one-vs-one decision values of every training window from 5-fold CV (stratified,
    fixed seed), one Platt sigmoid per pair of skills on them (Lin, Lin and Weng 2007), and
    the SVM itself on all windows; the six fits are independent and run on FIT_THREADS
    threads, the folds' decision values in numpy (`_RbfOvo`, equal to libsvm's to
    rounding). predict_proba: the SVM's one-vs-one decision values, the
    sigmoids, and pairwise coupling (Wu, Lin and Weng 2004). Deterministic: the same rows
    give the same model. A scikit-learn classifier (fit, predict, predict_proba,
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
        r = _sigmoid(self.decision_function(X), self.A_, self.B_)
        return _couple(r, len(self.classes_))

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
    C, scores, _ = _c_search(Z, y, grid, folds)
    return C, scores


def _c_search(Z, y, grid, folds):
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
        pred = classes[np.argmax(_couple(_sigmoid(dec, A, B), len(classes)), axis=1)]
        scores[float(c)] = float((pred == y).mean())
    best = max(scores.values())
    C = min(
        (c for c, s in scores.items() if s >= best - 1e-12),
        key=lambda c: abs(np.log10(c / DEFAULT_C)),
    )
    return C, scores, decs[C] if k == CALIBRATION_FOLDS else None


def _rbf_gamma(gamma: str | float, X: np.ndarray) -> float:
    """The RBF gamma of an SVC fitted on the rows X, from its public `gamma` parameter:
    'scale' is 1 / (n_features var(X)) (1 where X does not vary), 'auto' 1 / n_features
    (what SVC.fit computes; its own copy is private)."""
    if gamma == 'scale':
        var = float(X.var())
        return 1.0 / (X.shape[1] * var) if var != 0 else 1.0
    if gamma == 'auto':
        return 1.0 / X.shape[1]
    return float(gamma)


class _RbfOvo:
    """The one-vs-one decision values of a fitted RBF SVC in numpy, positive for the first
    class of each pair (libsvm's sign for any number of classes): the kernel against the
    support vectors and, per pair, the dual coefficients of the two classes' support
    vectors. Equal to libsvm's own values to rounding (its kernel sums in another order);
    for hundreds of rows a tenth of the time of SVC.decision_function. `fit_rows`: the rows
    the SVC was fitted on (its gamma, `_rbf_gamma`)."""

    def __init__(self, svm, fit_rows: np.ndarray):
        self.sv = np.ascontiguousarray(svm.support_vectors_, dtype=np.float64)
        self.sv_sq = np.einsum('ij,ij->i', self.sv, self.sv)
        self.gamma = _rbf_gamma(svm.gamma, fit_rows)
        k = len(svm.classes_)
        bounds = np.concatenate(([0], np.cumsum(svm.n_support_)))
        ii, jj = _pairs(k)
        self.w = np.zeros((len(ii), len(self.sv)))
        for p, (i, j) in enumerate(zip(ii.tolist(), jj.tolist())):
            self.w[p, bounds[i] : bounds[i + 1]] = svm.dual_coef_[j - 1, bounds[i] : bounds[i + 1]]
            self.w[p, bounds[j] : bounds[j + 1]] = svm.dual_coef_[i, bounds[j] : bounds[j + 1]]
        self.b = svm.intercept_.copy()
        if k == 2:  # scikit-learn flips the binary signs relative to libsvm
            self.w, self.b = -self.w, -self.b

    def decision(self, X: np.ndarray) -> np.ndarray:
        """(n, pairs) for the rows of X (n, features)."""
        xx = np.einsum('ij,ij->i', X, X)[:, None]
        kern = np.exp(-self.gamma * np.maximum(self.sv_sq - 2.0 * (X @ self.sv.T) + xx, 0.0))
        return kern @ self.w.T + self.b

    def decision_one(self, x: np.ndarray) -> np.ndarray:
        """(pairs,) for one row x (features,)."""
        kern = np.exp(-self.gamma * np.maximum(self.sv_sq - 2.0 * (self.sv @ x) + x @ x, 0.0))
        return self.w @ kern + self.b


class _FastSvm:
    """numpy evaluation of a fitted MinMaxScaler + PlattSVC for one feature vector: RBF
    kernel against the support vectors, one-vs-one decision values (`_RbfOvo`), the Platt
    sigmoids and the same pairwise coupling, without scikit-learn's per-call overhead (tens
    of us instead of hundreds). It computes the same numbers as the Pipeline; SkillModel
    checks that at every fit, and tests/core/test_model.py on training and new windows."""

    def __init__(self, pipeline, Z: np.ndarray):
        scaler, model = pipeline.named_steps['scale'], pipeline.named_steps['svm']
        self.scale, self.offset = scaler.scale_.copy(), scaler.min_.copy()
        self.ovo = _RbfOvo(model.svm_, scaler.transform(Z))
        self.A, self.B = model.A_.copy(), model.B_.copy()
        self.k = k = len(model.svm_.classes_)
        self.ii, self.jj = _pairs(k)
        self.diag = np.arange(k)
        self.M = np.ones((k + 1, k + 1))
        self.M[k, k] = 0.0
        self.rhs = np.zeros(k + 1)
        self.rhs[k] = 1.0

    def scaled(self, z: np.ndarray) -> np.ndarray:
        return z * self.scale + self.offset

    def predict_proba_scaled(self, x: np.ndarray) -> np.ndarray:
        r = _sigmoid(self.ovo.decision_one(x), self.A, self.B)
        # _couple for one row, written out 2-D: the batched form costs more than the math.
        k = self.k
        R = np.zeros((k, k))
        R[self.ii, self.jj] = r
        R[self.jj, self.ii] = 1.0 - r
        M = self.M.copy()
        M[:k, :k] = -R.T * R
        M[self.diag, self.diag] = (R * R).sum(axis=0)
        p = np.clip(np.linalg.solve(M, self.rhs)[:k], 0.0, None)
        return p / p.sum()

    def predict_proba(self, z: np.ndarray) -> np.ndarray:
        return self.predict_proba_scaled(self.scaled(z))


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
    span and its width w_cf (at least NOVELTY_MIN_WIDTH). How far x lies outside skill c,
    summed over the features in units of c's own spread of each:

        e_c(x) = sum over f of max(0, lo_cf - x_f, x_f - hi_cf) / w_cf.

    The same measure of every training window of c against the range of the others of c
    (leave-one-out) gives t_c, its NOVELTY_QUANTILE (98th percentile). Then

        novelty(x) = min over skills c of e_c(x) / t_c:

    0 inside some skill's ranges, 1 as far out as that skill's 2 % least typical
    windows were from the rest, above 1 unlike every known skill. Per feature and per
    skill, because an unknown skill usually differs from its nearest known one in a few
    features only (a hand-over is a press that wanders; an insert a press that goes down
    a hole): a distance over all 30 features dilutes those few in the many that agree,
    while a range keeps each (docs/recognition.md: measured against the k-nearest-neighbour
    distance this replaced). A skill with one training window (just added by a correction)
    gets the median t of the others; no skill with 2 windows: 0.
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
        X = np.asarray(X, dtype=np.float64)
        if self.lo is None:
            return np.zeros(len(X))
        out = np.maximum(self.lo[None] - X[:, None], X[:, None] - self.hi[None])  # (n, c, f)
        e = (np.maximum(out, 0.0) / self.width[None]).sum(axis=2)
        return (e / self.t[None]).min(axis=1)

    def describe(self) -> dict:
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


@dataclass(frozen=True)
class WindowLabel:
    """The model's verdict on one window. `confidence` is the calibrated probability of
    `skill` among the skills the model knows; it is not lowered for an unfamiliar window
    (the probabilities answer "which known skill is it most like", `unfamiliar` answers
    "is it like any of them"; docs/recognition.md)."""

    skill: str
    probabilities: np.ndarray
    confidence: float
    novelty: float
    unfamiliar: bool
    features: np.ndarray  # the window's Table I features (30,), kept for a correction


class SkillModel(ClassifierMixin, BaseEstimator):
    """The skill classifier the classifier node, training and bag labelling use, as a
    scikit-learn estimator: parameters in `__init__`, learning in `fit(X, y)`, batch
    `predict` / `predict_proba` on (n, 30) Table I feature matrices, and what was learned
    in attributes ending in `_`. `label(window)` is the one window-level call: a contact
    window's skill, probabilities, novelty and unfamiliar flag (a SkillLabel's content).

    Parameters:
        C: the SVM's C; None chooses it by 5-fold cross-validation over C_GRID at fit
            (Sec. IV-D; the paper found 100).
        gamma: the RBF kernel's gamma, as SVC takes it ('scale': 1 / (30 var(X))).
        trained_on, model_version, extra_metadata: what the model file records about
            where the model came from; `fit` learns nothing from them.

    Learned (by `fit`, or `load`, which re-fits on the file's windows):
        classes_: the skills (an object array of str), in KROCO order; predict_proba's columns.
        C_: the C used (the chosen one when C is None); c_search_: that search's
            {'grid', 'cv_accuracy'}, or None when C was given.
        pipeline_: MinMaxScaler -> PlattSVC (None for a model of one skill);
            scaler_: the fitted MinMaxScaler; novelty_: the `Novelty` measure;
            fast_path_: the numpy evaluation of one row (`_FastSvm`), None where it
            does not reproduce the Pipeline.
        training_features_ (n, 30, read-only), training_skills_ (n names),
        n_training_windows_, n_features_in_ (30).
    """

    #: The Table I feature names, the columns of every X this model takes.
    feature_names: tuple[str, ...] = tuple(FEATURE_NAMES)

    def __init__(
        self,
        C: float | None = None,
        gamma: str | float = 'scale',
        trained_on: str = '',
        model_version: int = 1,
        extra_metadata: dict | None = None,
    ):
        self.C = C
        self.gamma = gamma
        self.trained_on = trained_on
        self.model_version = model_version
        self.extra_metadata = extra_metadata

    # -- learning -----------------------------------------------------------------------
    def fit(self, X, y) -> SkillModel:
        """Learn from training windows: X (n, 30) Table I features, y their n skills."""
        Z = np.array(X, dtype=np.float64)  # a copy: the model keeps its training rows
        if Z.ndim != 2 or Z.shape[1] != N_FEATURES:
            raise ValueError(f'training features must be (n, {N_FEATURES}), got {Z.shape}')
        labels = [skill_id(s) for s in y]
        if len(labels) != len(Z):
            raise ValueError(f'{len(Z)} feature rows but {len(labels)} skills')
        if len(Z) == 0:
            raise ValueError('no training windows')
        if not np.isfinite(Z).all():
            raise ValueError('training features contain NaN or infinite values')
        ids = np.array([SKILLS.index(s) for s in labels], dtype=np.int64)
        classes = np.unique(ids)  # sorted class ids = SKILLS order
        oof = None
        self.c_search_: dict[str, Any] | None = None
        if self.C is None:
            C, scores, oof = _c_search(Z, ids, C_GRID, 5)
            self.c_search_ = {
                'grid': list(C_GRID),
                'cv_accuracy': {str(k): v for k, v in scores.items()},
            }
        else:
            C = float(self.C)
        self.C_ = float(C)
        self.classes_ = np.array([SKILLS[i] for i in classes], dtype=object)  # of str
        self.n_features_in_ = N_FEATURES
        Z.setflags(write=False)
        self.training_features_ = Z
        self.training_skills_ = labels
        self.n_training_windows_ = len(Z)
        self.pipeline_ = None
        self.fast_path_: _FastSvm | None = None
        if len(classes) > 1:
            self.pipeline_ = make_pipeline(self.C_, self.gamma)
            with _quiet():
                self.pipeline_.fit(Z, ids, svm__oof_decision=oof)
            self.fast_path_ = self._checked_fast_path()
            self.scaler_ = self.pipeline_.named_steps['scale']
        else:
            from sklearn.preprocessing import MinMaxScaler

            self.scaler_ = MinMaxScaler().fit(Z)
        self.novelty_ = Novelty(
            Z * self.scaler_.scale_ + self.scaler_.min_, ids, list(self.classes_)
        )
        return self

    def retrained(
        self, extra_windows_features: np.ndarray, extra_skills: Sequence[str]
    ) -> SkillModel:
        """A new model trained on this model's training set plus k extra (k, 30) feature rows
        with their skills (the teacher's corrections); model_version + 1. A skill the model
        did not know yet becomes a new class. The same C is kept (no new search), so a
        retraining costs one fit."""
        extra = (
            np.asarray(extra_windows_features, dtype=np.float64).reshape(-1, N_FEATURES)
            if np.size(extra_windows_features)
            else np.empty((0, N_FEATURES))
        )
        extra_skills = list(extra_skills)
        if len(extra) != len(extra_skills):
            raise ValueError(f'{len(extra)} extra feature rows but {len(extra_skills)} skills')
        provenance = self._extra_metadata()
        n_extra = len(extra) + int(provenance.get('n_corrections', 0))
        base = self.trained_on.split(' + ')[0]
        return SkillModel(
            C=self.C_,
            gamma=self.gamma,
            model_version=self.model_version + 1,
            trained_on=f'{base} + {n_extra} corrections',
            extra_metadata=dict(provenance, n_corrections=n_extra),
        ).fit(np.vstack([self.training_features_, extra]), self.training_skills_ + extra_skills)

    # -- use ----------------------------------------------------------------------------
    def predict_proba(self, X) -> np.ndarray:
        """Probabilities (n, len(classes_)) of the feature rows X (n, 30). One row takes the
        numpy path (tens of microseconds), more rows the Pipeline: the same numbers."""
        return self._proba(self._rows(X))

    def predict(self, X) -> np.ndarray:
        """The most probable skill of each feature row (n,): the label always agrees with the
        probabilities (and the confidence) reported beside it."""
        probs = self.predict_proba(X)  # first: NotFittedError before classes_ is read
        return self.classes_[np.argmax(probs, axis=1)]

    def novelty(self, X) -> np.ndarray:
        """How unlike the training windows each feature row of X (n, 30) is: (n,), >= 0;
        0 for a window as close to its nearest training windows as the typical training
        window is to its own, 1 at the spread's limit (`Novelty`). A window with novelty
        above 1 (`UNFAMILIAR_ABOVE`) is unfamiliar: ask the teacher."""
        return self._novelty(self._rows(X, 'have no novelty'))

    def label(self, window: Samples) -> WindowLabel:
        """Everything a SkillLabel says about one contact window: skill, probabilities,
        confidence (the skill's probability), novelty and the unfamiliar flag, with the
        window's Table I features; ValueError if the window is too short to measure."""
        z = extract(window)
        X = self._rows(z[None, :])  # checked once for both (the classifier's hot path)
        probs = self._proba(X)[0]
        best = int(np.argmax(probs))
        nov = float(self._novelty(X)[0])
        return WindowLabel(
            self.classes_[best], probs, float(probs[best]), nov, nov > UNFAMILIAR_ABOVE, z
        )

    def _proba(self, X: np.ndarray) -> np.ndarray:
        if self.pipeline_ is None:
            return np.ones((len(X), 1))
        if len(X) == 1 and self.fast_path_ is not None:
            return self.fast_path_.predict_proba(X[0])[None, :]
        with _quiet():
            return self.pipeline_.predict_proba(X)

    def _novelty(self, X: np.ndarray) -> np.ndarray:
        return self.novelty_(X * self.scaler_.scale_ + self.scaler_.min_)

    def _rows(self, X, what: str = 'cannot be labelled') -> np.ndarray:
        if not hasattr(self, 'training_features_'):  # check_is_fitted costs more per call
            from sklearn.exceptions import NotFittedError

            raise NotFittedError('this SkillModel is not fitted yet: call fit or load')
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != N_FEATURES:
            raise ValueError(f'feature rows must be (n, {N_FEATURES}), got {X.shape}')
        if not np.isfinite(X).all():
            raise ValueError(f'feature rows with NaN or infinite values {what}')
        return X

    def _extra_metadata(self) -> dict:
        """What the file records beyond the reserved fields: the given extra metadata and
        the C search of this fit (a loaded model carries its search in extra_metadata)."""
        extra = dict(self.extra_metadata or {})
        if self.c_search_ is not None:
            extra['c_search'] = self.c_search_
        return extra

    def _checked_fast_path(self) -> _FastSvm | None:
        pipeline = self.pipeline_
        assert pipeline is not None  # called only for a fitted model of two or more skills
        try:
            with _quiet():
                fast = _FastSvm(pipeline, self.training_features_)
            rows = self.training_features_[:: max(1, len(self.training_features_) // 16)][:16]
            with _quiet():
                ref = pipeline.predict_proba(rows)
            got = np.array([fast.predict_proba(r) for r in rows])
        except Exception:  # an SVC without the attributes we read
            return None
        # The same arithmetic in another order: equal to rounding, or not used at all.
        return fast if np.allclose(got, ref, rtol=0.0, atol=1e-9) else None

    # -- files --------------------------------------------------------------------------
    def metadata(self) -> dict:
        from kroco_ros import __version__

        return {
            'format': FORMAT,
            'format_version': FORMAT_VERSION,
            'kroco_ros_version': __version__,
            'features_version': FEATURES_VERSION,
            'resample_hz': RESAMPLE_HZ,
            'feature_names': list(self.feature_names),
            'skills': list(self.classes_),
            'trained_on': str(self.trained_on),
            'n_training_windows': self.n_training_windows_,
            'model_version': int(self.model_version),
            'hyperparameters': {
                'scaler': 'MinMaxScaler(0, 1)',
                'kernel': 'rbf',
                'C': self.C_,
                'gamma': self.gamma,
                'probability': (
                    f'Platt sigmoids per pair of skills on {CALIBRATION_FOLDS}-fold '
                    'out-of-fold decision values (Lin, Lin and Weng 2007), pairwise coupling '
                    '(Wu, Lin and Weng 2004)'
                ),
                'random_state': RANDOM_STATE,
            },
            'novelty': self.novelty_.describe(),
            'sklearn_version': _sklearn_version(),
            **{k: v for k, v in self._extra_metadata().items() if k not in _RESERVED},
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model atomically: `path` holds the old file or the complete new one."""
        from ..atomic import atomic_path

        path = Path(path)
        buf = io.BytesIO()
        np.savez_compressed(
            buf,
            metadata=np.array(json.dumps(self.metadata(), indent=1)),
            features=self.training_features_,
            skills=np.array(self.training_skills_, dtype='U32'),
        )
        with atomic_path(path) as tmp:
            tmp.write_bytes(buf.getvalue())
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> SkillModel:
        """Read and re-fit a saved model; ModelError (one line) if missing/corrupt/incompatible."""
        path = Path(path)
        if not path.exists():
            raise ModelError(f'{path}: no such model file')
        if path.is_dir():
            raise ModelError(f'{path}: is a directory, not a model file')
        try:
            with np.load(path, allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in ('metadata', 'features', 'skills') if k in npz.files}
        except Exception as e:  # zipfile.BadZipFile, ValueError, OSError, EOFError, ...
            raise ModelError(
                f'{path}: not a kroco_ros model file or corrupt ({type(e).__name__}: {e})'
            ) from None
        missing = {'metadata', 'features', 'skills'} - set(arrays)
        if missing:
            raise ModelError(
                f'{path}: not a kroco_ros model file (missing {", ".join(sorted(missing))})'
            )
        try:
            meta = json.loads(str(arrays['metadata']))
        except (ValueError, TypeError, RecursionError) as e:  # RecursionError: [[[[...
            raise ModelError(f'{path}: corrupt metadata ({e})') from None
        meta = _check_compatible(path, meta)
        Z, labels = arrays['features'], arrays['skills']
        if Z.dtype.kind not in 'fiu' or labels.dtype.kind not in 'US' or labels.ndim != 1:
            raise ModelError(
                f'{path}: corrupt: features of type {Z.dtype} and skills of type '
                f'{labels.dtype} {labels.shape} (expected numbers and a list of names)'
            )
        labels = [str(s) for s in labels.tolist()]
        if Z.ndim != 2 or Z.shape[1] != N_FEATURES or len(Z) != len(labels) or len(Z) == 0:
            raise ModelError(
                f'{path}: corrupt: features of shape {Z.shape} for {len(labels)} skills'
            )
        if int(meta.get('n_training_windows', len(Z))) != len(Z):
            raise ModelError(
                f'{path}: corrupt: metadata says {meta["n_training_windows"]} '
                f'training windows, file holds {len(Z)}'
            )
        if not np.isfinite(Z).all():
            raise ModelError(f'{path}: corrupt: training features contain NaN or infinite values')
        hp = meta.get('hyperparameters', {})
        try:
            model = cls(
                C=float(hp.get('C', DEFAULT_C)),
                gamma=hp.get('gamma', 'scale'),
                trained_on=str(meta.get('trained_on', '')),
                model_version=int(meta.get('model_version', 1)),
                extra_metadata={k: v for k, v in meta.items() if k not in _RESERVED},
            ).fit(Z, labels)
        except UnknownSkillError as e:
            raise ModelError(f'{path}: incompatible: {e}') from None
        except ValueError as e:
            raise ModelError(f'{path}: corrupt: {e}') from None
        if 'skills' in meta and list(meta['skills']) != list(model.classes_):
            raise ModelError(
                f'{path}: corrupt: metadata skills {meta["skills"]} do not match '
                f'the training windows {list(model.classes_)}'
            )
        return model


_RESERVED = {
    'format',
    'format_version',
    'kroco_ros_version',
    'features_version',
    'resample_hz',
    'feature_names',
    'skills',
    'trained_on',
    'n_training_windows',
    'model_version',
    'hyperparameters',
    'sklearn_version',
    'novelty',
}


def _check_compatible(path: Path, meta: dict) -> dict:
    """The metadata record with every field checked by its table (core/validation.py)."""
    from ..validation import FieldError, check_record, model_metadata_fields

    if not isinstance(meta, dict):
        raise ModelError(f'{path}: corrupt metadata (not a JSON record)')
    try:
        return check_record(meta, model_metadata_fields())
    except FieldError as e:
        raise ModelError(f'{path}: metadata {e}') from None


def _sklearn_version() -> str:
    import sklearn

    return sklearn.__version__
