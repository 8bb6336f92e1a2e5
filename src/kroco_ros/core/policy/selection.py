"""Choosing the policy's inputs and its number of HMM states from the demonstrations
(issue 24 item 4): nothing hand-picked unless asked for.

- Inputs: the second paper's ranking (eq. 1, `ranking.rank_inputs`: each conditioned
  wrench component's mutual information with the joint positions), on the samples while
  the teacher acts: up to the last non-zero command of each demonstration. After it the
  task is over (the ball is out, the box is still) and what the wrench does then (force z
  as the ball falls out) says nothing about how to act; ranked on every sample, force z
  came first. The top `k` are the inputs.
- States: the Bayesian information criterion, BIC = -2 ln L + p ln n, over the candidate
  numbers, p the free parameters of an ergodic full-covariance Gaussian HMM over inputs
  and commands: (N - 1) start, N (N - 1) transition, N D means and N D (D + 1) / 2
  covariance values, n the samples. The fewest states that explain the data.
"""

from __future__ import annotations

import numpy as np

from .hmm import fit_hmm
from .ranking import WRENCH_NAMES, rank_inputs


def acting(command: np.ndarray) -> int:
    """How many leading samples of a demonstration the teacher acts in: up to and with
    its last non-zero command (all of them if it never commanded)."""
    moving = np.flatnonzero(np.any(np.asarray(command) != 0, axis=1))
    return int(moving[-1]) + 1 if len(moving) else len(command)


def rank_while_acting(conditioned: list[np.ndarray], demos) -> dict[str, float]:
    """Mutual information of each wrench component (WRENCH_NAMES) with the joint
    positions, on the samples while the teacher acts."""
    ends = [acting(d.command) for d in demos]
    wrench = np.concatenate([c[:k] for c, k in zip(conditioned, ends)])
    joints = np.concatenate([d.joint_position[:k] for d, k in zip(demos, ends)])
    return dict(zip(WRENCH_NAMES, (float(v) for v in rank_inputs(wrench, joints))))


def top_inputs(mi: dict[str, float], k: int) -> tuple[str, ...]:
    """The `k` most informative components, in the order of a wrench row."""
    if not 1 <= k <= len(WRENCH_NAMES):
        raise ValueError(f'top-k must be 1 to {len(WRENCH_NAMES)}, got {k}')
    best = sorted(mi, key=lambda n: -mi[n])[:k]
    return tuple(n for n in WRENCH_NAMES if n in best)


def n_parameters(n_states: int, dims: int) -> int:
    return (n_states - 1) + n_states * (n_states - 1) + n_states * (dims + dims * (dims + 1) // 2)


def choose_states(
    sequences: list[np.ndarray], candidates=range(2, 9), seed: int = 0
) -> tuple[int, dict[int, float]]:
    """The number of states of least BIC, and the BIC of each candidate."""
    n = sum(len(s) for s in sequences)
    dims = sequences[0].shape[1]
    bic: dict[int, float] = {}
    for k in candidates:
        hmm, _ = fit_hmm(sequences, k, seed=seed)
        bic[int(k)] = float(-2.0 * hmm.loglik(sequences) + n_parameters(k, dims) * np.log(n))
    return min(bic, key=lambda k: bic[k]), bic
