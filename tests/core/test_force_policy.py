"""The force policy's pure core on arrays: HMM, forward recursion, GMR (paper eq. 2),
payload compensation, MI ranking, limits, model files and bad input."""

import itertools

import numpy as np
import pytest

from kroco_ros.core.conditioning import Payload
from kroco_ros.core.geometry import quat_to_matrix
from kroco_ros.core.policy.force_policy import Conditioning, ForcePolicy, PolicyError, PolicyRunner
from kroco_ros.core.policy.hmm import (
    OnlineGMR,
    fit_hmm,
    forward,
    gmr_batch,
    state_loglik,
)
from kroco_ros.core.policy.limits import limit_velocity
from kroco_ros.core.policy.payload import PayloadCompensator, inertial_wrench, tared
from kroco_ros.core.policy.ranking import mutual_information, rank_inputs


def _two_state_sequences(rng, n_seq=6, n=300):
    A = np.array([[0.95, 0.05], [0.1, 0.9]])
    means = np.array([[0.0, 0.0], [3.0, -2.0]])
    seqs = []
    for _ in range(n_seq):
        s, X = 0, []
        for _ in range(n):
            X.append(rng.normal(means[s], 0.5))
            s = rng.choice(2, p=A[s])
        seqs.append(np.array(X))
    return seqs, means


def test_baum_welch_increases_likelihood_and_finds_the_states():
    rng = np.random.default_rng(0)
    seqs, means = _two_state_sequences(rng)
    hmm, history = fit_hmm(seqs, 2, seed=0)
    assert len(history) >= 2  # iterations compared
    assert all(b >= a - 1e-6 * abs(a) for a, b in itertools.pairwise(history))
    found = hmm.means[np.argsort(hmm.means[:, 0])]
    assert np.allclose(found, means, atol=0.15)
    assert np.all(np.diag(hmm.A) > 0.8)


def test_online_recursion_equals_batch_forward_pass():
    rng = np.random.default_rng(1)
    seqs, _ = _two_state_sequences(rng, n_seq=3)
    hmm, _ = fit_hmm(seqs, 3, seed=0)
    # Input marginal: the first dimension only.
    T = seqs[0][:, :1]
    online = OnlineGMR(hmm, 1)
    alphas = []
    for x in T:
        online.step(x)
        alphas.append(online.alpha)
    batch, _ = forward(state_loglik(T, hmm.means[:, :1], hmm.covs[:, :1, :1]), hmm.A, hmm.pi)
    assert np.allclose(np.array(alphas), batch, atol=1e-12)
    # And the predictions are eq. 2 with the batch alphas.
    pred = np.array([OnlineGMR(hmm, 1).step(x)[0] for x in T[:1]])
    assert np.allclose(pred, gmr_batch(hmm, 1, T[:1]))


def test_gmr_recovers_a_known_linear_map():
    rng = np.random.default_rng(2)
    W = np.array([[0.5, -1.0], [2.0, 0.3]])
    seqs = []
    for _ in range(4):
        T = rng.normal(0.0, 1.0, (400, 2))
        seqs.append(np.hstack([T, T @ W.T + 0.01 * rng.normal(size=(400, 2))]))
    hmm, _ = fit_hmm(seqs, 3, seed=0)
    T = rng.normal(0.0, 1.0, (200, 2))
    pred = gmr_batch(hmm, 2, T)
    assert np.sqrt(np.mean((pred - T @ W.T) ** 2)) < 0.05


def _rotation_about_z(a):
    return np.array([0.0, 0.0, np.sin(a / 2), np.cos(a / 2)])


def test_dynamic_compensation_removes_the_payload_inertia():
    inertia = np.diag([0.002, 0.003, 0.004])
    pl = Payload(mass=0.5, com=(0.2, 0.0, 0.0), force_bias=(0.1, 0.0, -0.2))
    rate = 500.0
    t = np.arange(0, 2, 1 / rate)
    angle = 0.8 * np.sin(2 * np.pi * 1.5 * t)  # a brisk wrist oscillation about z
    w = 0.8 * 2 * np.pi * 1.5 * np.cos(2 * np.pi * 1.5 * t)
    al = -0.8 * (2 * np.pi * 1.5) ** 2 * np.sin(2 * np.pi * 1.5 * t)
    errs = {}
    for dynamic in (False, True):
        comp = PayloadCompensator(pl, inertia, dynamic=dynamic)
        res = []
        for k in range(len(t)):
            q = _rotation_about_z(angle[k])
            # What the sensor reads: weight and bias, plus the inertial part.
            fs, ms = pl.wrench(q)
            R = quat_to_matrix(q)
            fd, md = inertial_wrench(
                pl, inertia, R, np.array([0, 0, w[k]]), np.array([0, 0, al[k]]), np.zeros(3)
            )
            res.append(np.concatenate(comp(round(t[k] * 1e9), fs + fd, ms + md, q, np.zeros(3))))
        errs[dynamic] = np.sqrt(np.mean(np.array(res)[10:] ** 2, axis=0))
    # Gravity compensation alone leaves the inertial forces; the dynamic part removes most.
    assert errs[False][:2].max() > 0.5
    assert errs[True][:2].max() < 0.1 * errs[False][:2].max()
    assert errs[True][5] < 0.1 * errs[False][5]


def test_tare_finds_the_sensor_bias_in_the_tool_frame():
    pl = Payload(mass=0.4, com=(0.0, 0.0, 0.22), gravity=(0.0, 0.0, -9.81))
    truth = pl.with_bias((0.3, -0.1, 0.2), (0.01, 0.0, -0.02))
    q0 = np.array([0.0, np.sin(0.3), 0.0, np.cos(0.3)])
    f, m = truth.wrench(q0)
    found = tared(pl, f, m, q0)
    q1 = np.array([np.sin(0.4), 0.0, 0.0, np.cos(0.4)])  # elsewhere, the same bias holds
    for a, b in zip(found.wrench(q1), truth.wrench(q1)):
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_mutual_information_ranks_the_informative_component_first():
    rng = np.random.default_rng(3)
    q = rng.uniform(-1, 1, (3000, 2))
    W = rng.normal(size=(3000, 6))
    W[:, 3] = q[:, 0] + 0.05 * rng.normal(size=3000)
    W[:, 4] = q[:, 1] + 0.05 * rng.normal(size=3000)
    still = np.zeros((3000, 1))
    mi = rank_inputs(W, np.hstack([q, still]))
    assert set(np.argsort(mi)[-2:]) == {3, 4}
    assert mutual_information(W[:, 0], q[:, 0]) < 0.05


def test_limit_velocity_bounds_speed_and_acceleration_and_stops_on_nan():
    prev = np.zeros(3)
    out = limit_velocity(prev, np.array([5.0, -0.01, np.nan]), 1.0, 10.0, 0.01)
    assert np.allclose(out, [0.1, -0.01, 0.0])


def _policy(tmp_path, acceleration_limit=100.0):
    rng = np.random.default_rng(4)
    seqs = []
    for _ in range(3):
        T = rng.normal(0, 0.05, (300, 2))
        seqs.append(np.hstack([T, 4 * T]))
    hmm, _ = fit_hmm(seqs, 2, seed=0)
    pl = Payload()
    p = ForcePolicy(
        hmm,
        ('torque.x', 'torque.y'),
        (5, 6),
        7,
        Conditioning(pl, np.zeros((3, 3)), 20.0, 100.0, False),
        1.0,
        acceleration_limit,
        min_loglik=-20.0,
    )
    path = tmp_path / 'p.npz'
    p.save(path)
    return ForcePolicy.load(path)


def test_policy_file_round_trip_and_bad_files(tmp_path):
    p = _policy(tmp_path)
    assert p.inputs == ('torque.x', 'torque.y') and p.joints == (5, 6)
    (tmp_path / 'bad.npz').write_bytes(b'not a model')
    with pytest.raises(PolicyError):
        ForcePolicy.load(tmp_path / 'bad.npz')
    with pytest.raises(PolicyError):
        ForcePolicy.load(tmp_path / 'missing.npz')


def test_runner_stops_on_nan_and_unfitting_input_and_resumes(tmp_path):
    p = _policy(tmp_path)
    pose = np.array([0, 0, 0, 0, 0, 0, 1.0])
    r = PolicyRunner(p, np.zeros(6), pose[3:])
    good = np.array([0, 0, 0, 0.05, -0.03, 0])
    t = 0.0
    for _ in range(50):
        t += 0.01
        v = r.step(t, good, pose)
    assert np.all(v[[5, 6]] != 0) and np.all(v[:5] == 0) and r.reason == ''
    for bad in (np.full(6, np.nan), np.array([0, 0, 0, 50.0, 50.0, 0])):
        for _ in range(50):
            t += 0.01
            v = r.step(t, bad, pose)
        assert np.all(v == 0) and r.reason
    for _ in range(50):
        t += 0.01
        v = r.step(t, good, pose)
    assert np.all(v[[5, 6]] != 0) and r.reason == ''


def test_the_acceleration_limit_holds_whatever_the_stamps_do(tmp_path):
    """Issue 24 item 7: a gap in the wrench stamps (0.425 s seen at a loaded start-up) let
    one command jump from 0 to 0.235 rad/s; a gap, a repeat and a step back each allow at
    most one nominal period's change (5 rad/s^2 at 100 Hz: 0.05 rad/s)."""
    p = _policy(tmp_path, acceleration_limit=5.0)
    pose = np.array([0, 0, 0, 0, 0, 0, 1.0])
    good = np.array([0, 0, 0, 0.05, -0.03, 0])  # asks for about 0.2 and -0.12 rad/s
    r = PolicyRunner(p, np.zeros(6), pose[3:])
    step = 5.0 * 0.01 + 1e-12
    prev = r.step(0.0, good, pose).copy()
    assert np.abs(prev).max() <= step
    for t, most in ((0.425, step), (0.425, 0.0), (0.2, 0.0), (0.21, step), (0.22, step)):
        v = r.step(t, good, pose).copy()
        assert np.abs(v - prev).max() <= most + 1e-12, (t, v, prev)
        prev = v
    assert np.abs(prev).max() > 0.1  # and it did get going: three steps of 0.05


def test_a_replaced_input_is_what_the_model_sees(tmp_path):
    """The blind baselines (issue 24 item 2): with `replace_input` the model sees the
    replacement whatever the wrench says, so two different wrench streams command alike,
    and as a runner fed the replacement itself."""
    p = _policy(tmp_path)
    pose = np.array([0, 0, 0, 0, 0, 0, 1.0])
    seen = []
    fixed = np.array([0.04, -0.02])

    def replace(t, x):
        seen.append(x.copy())
        return fixed

    outs = []
    for torque in ([0.05, -0.03], [-0.06, 0.04]):
        r = PolicyRunner(p, np.zeros(6), pose[3:], replace_input=replace)
        w = np.array([0, 0, 0, *torque, 0])
        outs.append(np.array([r.step(0.01 * (k + 1), w, pose) for k in range(40)]))
    assert np.array_equal(outs[0], outs[1]) and np.any(outs[0][:, 5] != 0)
    assert not np.allclose(seen[0], seen[-1])  # it was given the real inputs, and ignored them
    plain = PolicyRunner(p, np.zeros(6), pose[3:])
    w = np.array([0, 0, 0, *fixed, 0])
    direct = np.array([plain.step(0.01 * (k + 1), w, pose) for k in range(40)])
    # The same input from the third sample on (the 20 Hz low-pass starts from the first).
    assert np.abs(direct[-1] - outs[0][-1]).max() < 0.05 * np.abs(direct[-1]).max()
