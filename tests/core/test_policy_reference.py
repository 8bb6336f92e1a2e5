"""The force policy's parts against what does not come from this project (issue 24 item 6):
the HMM against hmmlearn (a pinned test dependency) on the same data from the same
starting point, and the payload compensation against numbers worked out by hand for a
known mass and lever arm, not against the code's own model of them."""

from __future__ import annotations

import math

import numpy as np
from hmmlearn.hmm import GaussianHMM as ReferenceHMM

from kroco_ros.core.conditioning import Payload
from kroco_ros.core.policy.hmm import GaussianHMM, em_step
from kroco_ros.core.policy.payload import PayloadCompensator


def _data_and_start(seed=3, n_states=3, dims=2):
    rng = np.random.default_rng(seed)
    centres = rng.normal(0, 3, (n_states, dims))
    seqs = []
    for n in (120, 90):
        s = np.cumsum(rng.uniform(size=n) < 0.05) % n_states  # a state sequence
        seqs.append(centres[s] + rng.normal(0, 0.7, (n, dims)))
    start = GaussianHMM(
        pi=np.array([0.5, 0.3, 0.2]),
        A=np.full((n_states, n_states), 0.1) + 0.7 * np.eye(n_states),
        means=centres + rng.normal(0, 0.5, centres.shape),
        covs=np.stack([np.eye(dims) * (1.0 + i) for i in range(n_states)]),
    )
    return seqs, start


def _reference(start: GaussianHMM, n_iter: int = 1) -> ReferenceHMM:
    ref = ReferenceHMM(
        n_components=start.n_states,
        covariance_type='full',
        init_params='',
        params='stmc',
        n_iter=n_iter,
        tol=0.0,  # every step, whatever it gains
        min_covar=0.0,
        covars_prior=0.0,
        covars_weight=0.0,
        implementation='scaling',
    )
    ref.startprob_, ref.transmat_ = start.pi.copy(), start.A.copy()
    ref.means_, ref.covars_ = start.means.copy(), start.covs.copy()
    return ref


def test_the_likelihood_and_one_em_step_equal_hmmlearns():
    seqs, start = _data_and_start()
    X, lengths = np.concatenate(seqs), [len(s) for s in seqs]
    ref = _reference(start)
    assert math.isclose(start.loglik(seqs), ref.score(X, lengths), rel_tol=1e-12)
    ours, ll = em_step(seqs, start)
    ref.fit(X, lengths)
    assert math.isclose(ll, ref.monitor_.history[0], rel_tol=1e-12)  # before the step
    np.testing.assert_allclose(ours.pi, ref.startprob_, atol=1e-12)
    np.testing.assert_allclose(ours.A, ref.transmat_, atol=1e-12)
    np.testing.assert_allclose(ours.means, ref.means_, atol=1e-10)
    np.testing.assert_allclose(ours.covs, ref.covars_, atol=1e-10)
    # And the step did something: the parameters moved and the likelihood rose.
    assert np.abs(ours.means - start.means).max() > 0.05
    assert ours.loglik(seqs) > start.loglik(seqs)


def test_twenty_steps_stay_with_hmmlearn():
    seqs, hmm = _data_and_start(seed=8)
    X, lengths = np.concatenate(seqs), [len(s) for s in seqs]
    ref = _reference(hmm, n_iter=20)
    for _ in range(20):
        hmm, _ = em_step(seqs, hmm)
    ref.fit(X, lengths)
    assert ref.monitor_.iter == 20
    np.testing.assert_allclose(hmm.means, ref.means_, atol=1e-8)
    np.testing.assert_allclose(hmm.A, ref.transmat_, atol=1e-8)
    assert math.isclose(hmm.loglik(seqs), ref.score(X, lengths), rel_tol=1e-10)


def _about_x(deg):
    h = math.radians(deg) / 2
    return np.array([math.sin(h), 0.0, 0.0, math.cos(h)])


def _about_z(rad):
    return np.array([0.0, 0.0, math.sin(rad / 2), math.cos(rad / 2)])


def test_a_known_mass_on_a_known_lever_is_what_the_hand_calculation_says():
    # 1 kg, 0.1 m along the tool's z. Turned 90 degrees about the base x, the tool's z
    # points along base -y: the weight, 9.81 N down, on a 0.1 m lever along -y, gives
    # (-0.1 y) x (-9.81 z) = +0.981 Nm about base x.
    p = Payload(mass=1.0, com=(0.0, 0.0, 0.1), gravity=(0.0, 0.0, -9.81))
    f, m = p.wrench(_about_x(90))
    np.testing.assert_allclose(f, [0.0, 0.0, -9.81], atol=1e-12)
    np.testing.assert_allclose(m, [0.981, 0.0, 0.0], atol=1e-12)
    # Upright, the lever is vertical: no moment. So the compensation of exactly these
    # readings, a contact of 2 N along x added, leaves the contact alone.
    _, m0 = p.wrench(_about_x(0))
    np.testing.assert_allclose(m0, [0.0, 0.0, 0.0], atol=1e-12)
    comp = PayloadCompensator(p, np.zeros((3, 3)), dynamic=False)
    out_f, out_m = comp(0, [2.0, 0.0, -9.81], [0.981, 0.0, 0.0], _about_x(90))
    np.testing.assert_allclose(out_f, [2.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(out_m, [0.0, 0.0, 0.0], atol=1e-12)


def test_a_payload_spun_about_the_vertical_reads_its_centripetal_pull_and_it_is_removed():
    # 1 kg at 0.1 m along the tool's x, the sensor at the origin turning about the base z
    # at 2 rad/s. By hand: the mass needs m w^2 r = 1 * 4 * 0.1 = 0.4 N towards the axis,
    # so it pulls the sensor 0.4 N outwards, along its lever; the lever is horizontal and
    # the pull along it, so it adds no moment; its weight adds r x m g. A point mass: no
    # inertia of its own.
    m, r, w, rate = 1.0, 0.1, 2.0, 1000.0
    p = Payload(mass=m, com=(r, 0.0, 0.0), gravity=(0.0, 0.0, -9.81))
    comp = PayloadCompensator(p, np.zeros((3, 3)), dynamic=True)
    residual, static_only = [], []
    for k in range(400):
        t = k / rate
        a = w * t
        out = np.array([math.cos(a), math.sin(a), 0.0])  # the lever, in the base frame
        f_read = np.array([0.0, 0.0, -9.81 * m]) + 0.4 * out
        m_read = np.cross(r * out, [0.0, 0.0, -9.81 * m])
        f, mm = comp(round(t * 1e9), f_read, m_read, _about_z(a), np.zeros(3))
        if k >= 3:  # the pose's differences need three samples
            residual.append(np.concatenate([f, mm]))
            static_only.append(f_read - p.wrench(_about_z(a))[0])
    # Gravity compensation alone would leave the 0.4 N; the dynamic part removes it.
    assert np.allclose(np.linalg.norm(static_only, axis=1), 0.4, atol=1e-9)
    assert np.abs(residual).max() < 1e-3
