"""A fitted RBF SVM evaluated in numpy: the same numbers as scikit-learn, in less time.

`RbfOvo`: the one-vs-one decision values of a fitted SVC from its support vectors and dual
coefficients; the calibration folds use it (svm.py), a tenth of SVC.decision_function's
time for hundreds of rows. `FastSvm`: the whole MinMaxScaler -> PlattSVC pipeline for one
feature row, decision values, Platt sigmoids and pairwise coupling (calibration.py), in
tens of microseconds instead of the hundreds that scikit-learn's per-call checks cost; the
skill model labels one window with it. Both compute in another order than libsvm, so
they are equal to it to rounding: SkillModel checks FastSvm against the Pipeline at every
fit and uses it only where they agree.
"""

from __future__ import annotations

import numpy as np

from .calibration import ovo_pairs, pair_probabilities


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


class RbfOvo:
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
        ii, jj = ovo_pairs(k)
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


class FastSvm:
    """numpy evaluation of a fitted MinMaxScaler + PlattSVC for one feature vector: RBF
    kernel against the support vectors, one-vs-one decision values (`RbfOvo`), the Platt
    sigmoids and the same pairwise coupling, without scikit-learn's per-call overhead (tens
    of us instead of hundreds). It computes the same numbers as the Pipeline; SkillModel
    checks that at every fit, and tests/core/test_model.py on training and new windows.
    `Z`: the unscaled rows the Pipeline was fitted on."""

    def __init__(self, pipeline, Z: np.ndarray):
        scaler, model = pipeline.named_steps['scale'], pipeline.named_steps['svm']
        self.scale, self.offset = scaler.scale_.copy(), scaler.min_.copy()
        self.ovo = RbfOvo(model.svm_, scaler.transform(Z))
        self.A, self.B = model.A_.copy(), model.B_.copy()
        self.k = k = len(model.svm_.classes_)
        self.ii, self.jj = ovo_pairs(k)
        self.diag = np.arange(k)
        self.M = np.ones((k + 1, k + 1))
        self.M[k, k] = 0.0
        self.rhs = np.zeros(k + 1)
        self.rhs[k] = 1.0

    def predict_proba(self, z: np.ndarray) -> np.ndarray:
        """Probabilities over the skills (k,) of one unscaled feature row z (features,)."""
        x = z * self.scale + self.offset
        r = pair_probabilities(self.ovo.decision_one(x), self.A, self.B)
        # calibration.couple for one row, written out 2-D: the batched form costs more
        # than the math.
        k = self.k
        R = np.zeros((k, k))
        R[self.ii, self.jj] = r
        R[self.jj, self.ii] = 1.0 - r
        M = self.M.copy()
        M[:k, :k] = -R.T * R
        M[self.diag, self.diag] = (R * R).sum(axis=0)
        p = np.clip(np.linalg.solve(M, self.rhs)[:k], 0.0, None)
        return p / p.sum()
