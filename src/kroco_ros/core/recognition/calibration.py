"""Probabilities from an SVM's one-vs-one decision values: Platt sigmoids, pairwise coupling.

What SVC(probability=True) computed inside libsvm, here in the open (scikit-learn 1.9
deprecates that option): one Platt sigmoid per pair of skills, fitted to out-of-fold
decision values (Lin, Lin and Weng 2007), turns a pair's decision value into P(first skill
| one of the two); pairwise coupling (Wu, Lin and Weng 2004) turns the pairs' probabilities
into one probability per skill. Pure numpy on arrays; the SVM and its folds are in svm.py.
"""

from __future__ import annotations

import numpy as np


def ovo_pairs(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Class index pairs (i, j), i < j, in libsvm's one-vs-one order."""
    ii, jj = np.triu_indices(k, 1)
    return ii, jj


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


def platt_sigmoids(dec: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Platt (A, B) of every one-vs-one pair, on the rows of its two skills."""
    classes = np.unique(y)
    ii, jj = ovo_pairs(len(classes))
    A, B = np.zeros(len(ii)), np.zeros(len(ii))
    for p, (i, j) in enumerate(zip(ii.tolist(), jj.tolist())):
        rows = (y == classes[i]) | (y == classes[j])
        A[p], B[p] = _platt_fit(dec[rows, p], y[rows] == classes[i])
    return A, B


def pair_probabilities(dec: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """P(first skill of the pair | one of the two) from each pair's decision value by the
    pair's Platt sigmoid, kept within [1e-7, 1 - 1e-7] (libsvm's bounds)."""
    return np.clip(1.0 / (1.0 + np.exp(A * dec + B)), 1e-7, 1.0 - 1e-7)


def couple(r: np.ndarray, k: int) -> np.ndarray:
    """Class probabilities (n, k) from pairwise ones r (n, pairs), r[:, p] = P(i | i or j):
    Wu, Lin and Weng (2004), method 2, min p'Qp subject to sum p = 1, solved exactly as
    its (k+1) x (k+1) linear system (libsvm iterates towards the same optimum)."""
    ii, jj = ovo_pairs(k)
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
