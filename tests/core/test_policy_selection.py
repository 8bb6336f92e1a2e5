"""The policy's inputs and states chosen from the data (issue 24 item 4)."""

from __future__ import annotations

import numpy as np
import pytest

from kroco_ros.core.policy.force_policy import Demonstration
from kroco_ros.core.policy.hmm import fit_hmm
from kroco_ros.core.policy.ranking import rank_inputs
from kroco_ros.core.policy.selection import (
    acting,
    choose_states,
    n_parameters,
    rank_while_acting,
    top_inputs,
)


def test_acting_ends_with_the_last_command():
    cmd = np.zeros((10, 2))
    cmd[[2, 6], 1] = 0.3
    assert acting(cmd) == 7 and acting(np.zeros((5, 2))) == 5


def test_the_ranking_uses_the_samples_while_the_teacher_acts():
    """Torque y follows the joint while the teacher acts; force z jumps only after the
    last command (the ball falling out): the ranking is of the acting samples alone."""
    rng = np.random.default_rng(2)
    demos, conditioned = [], []
    for _ in range(4):
        n, k = 300, 200
        q = np.concatenate([np.linspace(0, 0.3, k), np.full(n - k, 0.3)])
        joints = np.column_stack([q, np.zeros(n)])
        w = rng.normal(0, 0.01, (n, 6))
        w[:k, 4] += 5 * q[:k]  # torque y: the tilt while acting
        w[k:, 2] += rng.uniform(2, 6, n - k) * np.arange(n - k)  # force z: after it
        cmd = np.zeros((n, 2))
        cmd[:k, 0] = 0.1
        demos.append(Demonstration(np.arange(n) / 100, w, np.zeros((n, 7)), joints, cmd, None))
        conditioned.append(w)
    mi = rank_while_acting(conditioned, demos)
    assert max(mi, key=mi.get) == 'torque.y'
    acted = rank_inputs(
        np.concatenate([c[:200] for c in conditioned]),
        np.concatenate([d.joint_position[:200] for d in demos]),
    )
    assert list(mi.values()) == pytest.approx(acted.tolist())
    every = rank_inputs(
        np.concatenate(conditioned), np.concatenate([d.joint_position for d in demos])
    )
    assert every[2] > 2 * acted[2]  # force z: informative only after the teacher stopped
    assert top_inputs(mi, 1) == ('torque.y',)
    assert len(top_inputs(mi, 3)) == 3
    with pytest.raises(ValueError, match='top-k'):
        top_inputs(mi, 0)


def test_bic_finds_the_number_of_states_the_data_has():
    rng = np.random.default_rng(4)
    centres = np.array([[0.0, 0.0], [6.0, 0.0], [0.0, 6.0]])
    seqs = []
    for _ in range(3):
        s = np.cumsum(rng.uniform(size=400) < 0.03) % 3
        seqs.append(centres[s] + rng.normal(0, 0.5, (400, 2)))
    n, bic = choose_states(seqs, range(1, 6))
    assert n == 3, bic
    # The penalty is the parameter count of an ergodic full-covariance HMM.
    assert n_parameters(3, 2) == 2 + 6 + 3 * (2 + 3)
    hmm, _ = fit_hmm(seqs, 3)
    want = -2 * hmm.loglik(seqs) + n_parameters(3, 2) * np.log(1200)
    assert bic[3] == pytest.approx(want)
