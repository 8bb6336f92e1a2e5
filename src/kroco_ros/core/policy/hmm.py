"""Ergodic Gaussian HMM (Baum-Welch) and HMM-weighted GMR, force-domain LfD paper Secs. 4-5.

Written here rather than taken from hmmlearn: hmmlearn does Baum-Welch well but is in
limited maintenance and a compiled extension pinned to numpy's ABI, and the policy needs
the same emission densities online on the input marginals only (torques), with a forward
recursion hmmlearn does not offer. The fit is Rabiner's (1989) scaled forward-backward
over several sequences, full covariances, k-means initialisation, every transition
allowed (ergodic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LOG_2PI = np.log(2.0 * np.pi)


def gaussian_logpdf(X: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """log N(x; mean, cov) of each row of X."""
    L = np.linalg.cholesky(cov)
    z = np.linalg.solve(L, (X - mean).T)
    return -0.5 * (np.sum(z * z, axis=0) + len(mean) * LOG_2PI) - np.sum(np.log(np.diag(L)))


def state_loglik(X: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """(n, N) log emission densities of every row of X under every state."""
    return np.stack([gaussian_logpdf(X, m, c) for m, c in zip(means, covs)], axis=1)


def forward_step(alpha: np.ndarray | None, A: np.ndarray, pi: np.ndarray, logb: np.ndarray):
    """One step of the scaled forward recursion (Rabiner eq. 19-20, normalised).

    alpha_t(j) proportional to [sum_i alpha_{t-1}(i) a_ij] b_j(o_t); alpha=None starts with pi.
    Returns (alpha_t normalised to sum 1, log of the scale, i.e. log p(o_t | o_1..t-1)).
    """
    prior = pi if alpha is None else alpha @ A
    m = float(np.max(logb))
    a = prior * np.exp(logb - m)
    s = float(np.sum(a))
    if not np.isfinite(s) or s <= 0.0:
        return None, -np.inf
    return a / s, m + np.log(s)


def forward(logB: np.ndarray, A: np.ndarray, pi: np.ndarray) -> tuple[np.ndarray, float]:
    """Batch scaled forward pass: (n, N) normalised alphas and the sequence log-likelihood."""
    n, N = logB.shape
    alphas = np.empty((n, N))
    ll = 0.0
    alpha = None
    for t in range(n):
        alpha, c = forward_step(alpha, A, pi, logB[t])
        if alpha is None:
            raise FloatingPointError('observation impossible under every state')
        alphas[t] = alpha
        ll += c
    return alphas, ll


def _backward(logB: np.ndarray, A: np.ndarray, scales: np.ndarray) -> np.ndarray:
    n, N = logB.shape
    beta = np.ones((n, N))
    for t in range(n - 2, -1, -1):
        m = np.max(logB[t + 1])
        b = A @ (np.exp(logB[t + 1] - m) * beta[t + 1])
        beta[t] = b / np.exp(scales[t + 1] - m)
    return beta


@dataclass
class GaussianHMM:
    pi: np.ndarray  # (N,)
    A: np.ndarray  # (N, N) rows sum to 1
    means: np.ndarray  # (N, D)
    covs: np.ndarray  # (N, D, D)

    @property
    def n_states(self) -> int:
        return len(self.pi)

    def loglik(self, sequences: list[np.ndarray]) -> float:
        return sum(
            forward(state_loglik(X, self.means, self.covs), self.A, self.pi)[1] for X in sequences
        )


def fit_hmm(
    sequences: list[np.ndarray],
    n_states: int,
    n_iter: int = 100,
    tol: float = 1e-4,
    reg: float = 1e-6,
    seed: int = 0,
) -> tuple[GaussianHMM, list[float]]:
    """Baum-Welch on several sequences of (n_i, D) observations; returns the model and the
    log-likelihood after each iteration (non-decreasing up to rounding).

    `reg` is added to every covariance's diagonal, relative to each dimension's variance,
    so that a state on a near-constant stretch stays well defined.
    """
    from sklearn.cluster import KMeans

    X_all = np.concatenate(sequences)
    D = X_all.shape[1]
    floor = reg * np.diag(np.var(X_all, axis=0) + 1e-12)
    km = KMeans(n_clusters=n_states, n_init=5, random_state=seed).fit(X_all)
    means = km.cluster_centers_.copy()
    covs = np.empty((n_states, D, D))
    for i in range(n_states):
        Xi = X_all[km.labels_ == i]
        covs[i] = (np.cov(Xi.T) if len(Xi) > D else np.cov(X_all.T)) + floor
    A = np.full((n_states, n_states), 1.0 / n_states)  # ergodic: every transition allowed
    pi = np.full(n_states, 1.0 / n_states)
    hmm = GaussianHMM(pi, A, means, covs)
    history: list[float] = []
    for _ in range(n_iter):
        hmm, ll = em_step(sequences, hmm, floor)
        history.append(ll)
        if len(history) > 1 and abs(history[-1] - history[-2]) < tol * abs(history[-2]):
            break
    return hmm, history


def em_step(
    sequences: list[np.ndarray], hmm: GaussianHMM, floor: np.ndarray | float = 0.0
) -> tuple[GaussianHMM, float]:
    """One Baum-Welch iteration (Rabiner's E and M steps, every sequence): the updated
    model and the log-likelihood of the sequences under `hmm`, the model before the step.
    `floor` is added to every updated covariance."""
    pi, A, means, covs = hmm.pi, hmm.A, hmm.means, hmm.covs
    n_states, D = means.shape
    g_sum = np.zeros(n_states)
    xi_sum = np.zeros((n_states, n_states))
    pi_sum = np.zeros(n_states)
    mx = np.zeros((n_states, D))
    mxx = np.zeros((n_states, D, D))
    ll = 0.0
    for X in sequences:
        logB = state_loglik(X, means, covs)
        alphas = np.empty_like(logB)
        scales = np.empty(len(X))
        alpha = None
        for t in range(len(X)):
            alpha, scales[t] = forward_step(alpha, A, pi, logB[t])
            alphas[t] = alpha
        ll += float(np.sum(scales))
        beta = _backward(logB, A, scales)
        gamma = alphas * beta
        gamma /= gamma.sum(axis=1, keepdims=True)
        m = np.max(logB[1:], axis=1, keepdims=True)
        b = np.exp(logB[1:] - m) * beta[1:]
        xi = alphas[:-1, :, None] * A[None] * b[:, None, :]
        xi /= xi.sum(axis=(1, 2), keepdims=True)
        xi_sum += xi.sum(axis=0)
        pi_sum += gamma[0]
        g_sum += gamma.sum(axis=0)
        mx += gamma.T @ X
        mxx += np.einsum('ti,tj,tk->ijk', gamma, X, X)
    w = np.maximum(g_sum, 1e-12)
    new_means = mx / w[:, None]
    new_covs = mxx / w[:, None, None] - np.einsum('ij,ik->ijk', new_means, new_means) + floor
    new_covs = 0.5 * (new_covs + new_covs.transpose(0, 2, 1))
    return (
        GaussianHMM(
            pi_sum / pi_sum.sum(), xi_sum / xi_sum.sum(axis=1, keepdims=True), new_means, new_covs
        ),
        ll,
    )


def gmr_terms(hmm: GaussianHMM, n_in: int):
    """Per-state regression of outputs on inputs (paper eq. 2): offsets and gains.

    Returns (mu_in (N, n_in), inv Sigma_TT and log-det for the input marginals, b (N, n_out),
    K (N, n_out, n_in)) with the state's prediction b_i + K_i (T - mu_T,i).
    """
    mu_in = hmm.means[:, :n_in]
    S_in = hmm.covs[:, :n_in, :n_in]
    S_oi = hmm.covs[:, n_in:, :n_in]
    K = np.einsum('noi,nij->noj', S_oi, np.linalg.inv(S_in))
    return mu_in, S_in, hmm.means[:, n_in:], K


class OnlineGMR:
    """HMM-weighted GMR, one sample at a time (paper eq. 2).

    The forward variable alpha uses the input (torque) marginals only,
    N(T; mu_T,i, Sigma_TT,i), since the velocities are what is predicted; alpha then weights
    each state's linear regression mu_w,i + Sigma_wT,i Sigma_TT,i^-1 (T - mu_T,i).
    """

    def __init__(self, hmm: GaussianHMM, n_in: int):
        self.hmm = hmm
        self.n_in = n_in
        self.mu_in, self.S_in, self.b, self.K = gmr_terms(hmm, n_in)
        self.alpha: np.ndarray | None = None

    def reset(self) -> None:
        self.alpha = None

    def input_loglik(self, T: np.ndarray) -> np.ndarray:
        return state_loglik(np.atleast_2d(T), self.mu_in, self.S_in)[0]

    def step(self, T: np.ndarray) -> tuple[np.ndarray | None, float]:
        """(predicted outputs, log p(T_t | T_1..t-1)); outputs None if T fits no state."""
        T = np.asarray(T, dtype=float)
        alpha, c = forward_step(self.alpha, self.hmm.A, self.hmm.pi, self.input_loglik(T))
        if alpha is None:
            return None, c
        self.alpha = alpha
        d = T - self.mu_in
        per_state = self.b + np.einsum('noi,ni->no', self.K, d)
        return alpha @ per_state, c


def gmr_batch(hmm: GaussianHMM, n_in: int, T: np.ndarray) -> np.ndarray:
    """Eq. 2 over a whole input sequence with the batch forward pass (for tests/analysis)."""
    mu_in, S_in, b, K = gmr_terms(hmm, n_in)
    alphas, _ = forward(state_loglik(T, mu_in, S_in), hmm.A, hmm.pi)
    per_state = b[None] + np.einsum('noi,tni->tno', K, T[:, None, :] - mu_in[None])
    return np.einsum('tn,tno->to', alphas, per_state)
