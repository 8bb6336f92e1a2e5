"""Signal conditioning on arrays: the filter streams what it computes offline, payload
identification recovers a known payload, compensation removes it in any orientation,
re-zeroing removes a drifted bias but never a contact, and nothing is on by default."""

from __future__ import annotations

import numpy as np
import pytest

from kroco_ros.core.conditioning import (
    Conditioner,
    ConditioningParams,
    LowPassFilter,
    Payload,
    PayloadError,
    RezeroParams,
    identify_payload,
    merge_still_blocks,
    still_blocks,
)
from kroco_ros.core.geometry import rotvec_to_quat

PAYLOAD = Payload(1.3, (0.01, -0.02, 0.09), (0.4, -0.3, 0.2), (0.02, -0.015, 0.01))


def _random_orientations(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_streaming_filter_gives_the_offline_values_also_across_a_gap():
    rng = np.random.default_rng(0)
    t = np.arange(3000) / 1000.0
    t[1500:] += 0.5  # a dropout of half a second restarts the filter
    X = rng.normal(size=(3000, 6)) + np.sin(2 * np.pi * 3 * t)[:, None]
    f = LowPassFilter(20.0, 1000.0, order=4)
    offline = f.filter(X, t)
    online = np.array([f.step(X[k], t[k]) for k in range(len(X))])
    np.testing.assert_allclose(online, offline, rtol=0, atol=1e-12)
    # A restart starts in the steady state of the new sample: no ringing after the gap.
    assert abs(offline[1500] - X[1500]).max() < 1e-12


def test_filter_passes_a_constant_and_removes_most_white_noise():
    rng = np.random.default_rng(1)
    X = np.full((4000, 6), 3.0) + rng.normal(0, 0.06, size=(4000, 6))
    Y = LowPassFilter(20.0, 1000.0).filter(X)
    assert abs(Y[1000:].mean() - 3.0) < 0.01
    # 20 Hz of 500 Hz bandwidth: about sqrt(20 / 500) of the noise is left.
    assert Y[1000:].std() < 0.3 * X.std()


def test_filter_rejects_a_cutoff_at_or_above_nyquist():
    with pytest.raises(ValueError, match='half the sample rate'):
        LowPassFilter(300.0, 500.0)


def test_filter_warns_once_when_the_stream_runs_at_another_rate():
    f = LowPassFilter(20.0, 1000.0)
    for k in range(1000):
        f.step(np.zeros(6), k / 500.0)
    w = f.warnings()
    assert len(w) == 1 and '500 Hz' in w[0]
    assert f.warnings() == []


def _still_wrench(payload, q, rng, noise=(0.0, 0.0)):
    f, m = payload.wrench(q)
    return f + rng.normal(0, noise[0], f.shape), m + rng.normal(0, noise[1], m.shape)


def test_identify_payload_recovers_mass_centre_of_mass_and_bias():
    rng = np.random.default_rng(2)
    q = _random_orientations(rng, 8)
    f, m = _still_wrench(PAYLOAD, q, rng, noise=(0.01, 0.0005))
    got = identify_payload(q, f, m)
    assert got.mass == pytest.approx(PAYLOAD.mass, abs=0.01)
    np.testing.assert_allclose(got.com, PAYLOAD.com, atol=2e-3)
    np.testing.assert_allclose(got.force_bias, PAYLOAD.force_bias, atol=0.02)
    np.testing.assert_allclose(got.torque_bias, PAYLOAD.torque_bias, atol=2e-3)
    assert got.poses == 8 and got.residual_force < 0.02
    # Compensation then leaves only the noise, in orientations never seen.
    q2 = _random_orientations(rng, 50)
    f2, m2 = PAYLOAD.wrench(q2)
    rf, rm = got.subtract(f2, m2, q2)
    assert np.abs(rf).max() < 0.1 and np.abs(rm).max() < 0.01


def test_identify_payload_refuses_poses_that_only_turn_about_gravity():
    # Turning about the vertical never changes the weight seen in the tool frame's z.
    ang = np.linspace(0, np.pi, 6)
    q = rotvec_to_quat(np.outer(ang, [0.0, 0.0, 1.0]))
    f, m = PAYLOAD.wrench(q)
    with pytest.raises(PayloadError, match='at least 3 orientations'):
        identify_payload(q, f, m)
    with pytest.raises(PayloadError, match='at least 3'):
        identify_payload(q[:2], f[:2], m[:2])


def test_one_sample_and_many_samples_subtract_the_same():
    rng = np.random.default_rng(3)
    q = _random_orientations(rng, 20)
    f, m = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    many = PAYLOAD.subtract(f, m, q)
    for k in range(20):
        one = PAYLOAD.subtract(f[k], m[k], q[k])
        np.testing.assert_allclose(one[0], many[0][k], atol=1e-12)
        np.testing.assert_allclose(one[1], many[1][k], atol=1e-12)


def test_payload_file_round_trip_and_bad_files(tmp_path):
    path = tmp_path / 'payload.yaml'
    PAYLOAD.save(path)
    assert Payload.load(path) == PAYLOAD
    (tmp_path / 'bad.yaml').write_text('mass: 1.0\ncomm: [0, 0, 0]\n')
    with pytest.raises(PayloadError, match='unknown payload field'):
        Payload.load(tmp_path / 'bad.yaml')
    (tmp_path / 'nan.yaml').write_text('mass: .nan\n')
    with pytest.raises(PayloadError, match='finite'):
        Payload.load(tmp_path / 'nan.yaml')
    with pytest.raises(PayloadError, match='cannot read'):
        Payload.load(tmp_path / 'missing.yaml')


def test_a_payload_identified_with_the_driver_compensating_is_refused_without_it():
    p = Payload(0.0, driver_subtracts_payload=True)
    with pytest.raises(PayloadError, match='identify it again'):
        ConditioningParams(payload=p, driver_subtracts_payload=False)
    with pytest.raises(PayloadError, match='twice'):
        ConditioningParams(payload=PAYLOAD, driver_subtracts_payload=True)
    ConditioningParams(payload=p, driver_subtracts_payload=True)


def test_default_conditioning_changes_nothing():
    c = Conditioner()
    assert not c.params.active
    f, m = np.array([1.0, -2.0, 3.0]), np.array([0.1, 0.2, -0.3])
    got = c(123, f, m, np.array([0.0, 0.0, 0.0, 1.0]))
    assert np.array_equal(got[0], f) and np.array_equal(got[1], m)


def _stream(rng, n=6000, rate=1000.0):
    """Still for 2 s, turning for 2 s, still again: wrench = payload + noise."""
    t_ns = (np.arange(n) * (1e9 / rate)).astype(np.int64)
    ang = np.clip((np.arange(n) - 2000) / 2000, 0, 1) * 1.2
    axis = np.array([1.0, 0.5, 0.0]) / np.linalg.norm([1.0, 0.5, 0.0])
    q = rotvec_to_quat(ang[:, None] * axis)
    f, m = _still_wrench(PAYLOAD, q, rng, noise=(0.06, 0.003))
    return t_ns, f, m, q


def test_conditioner_offline_equals_streaming_with_payload_and_filter():
    rng = np.random.default_rng(4)
    t_ns, f, m, q = _stream(rng)
    params = ConditioningParams(cutoff_hz=15.0, rate_hz=1000.0, payload=PAYLOAD)
    F, M = Conditioner(params).condition(t_ns, f, m, q)
    c = Conditioner(params)
    online = [c(int(t_ns[k]), f[k], m[k], q[k]) for k in range(len(t_ns))]
    np.testing.assert_allclose(np.array([o[0] for o in online]), F, atol=1e-12)
    np.testing.assert_allclose(np.array([o[1] for o in online]), M, atol=1e-12)
    # The payload is gone through the whole rotation; the filter took most noise too.
    assert np.abs(F).max() < 0.15 and np.abs(M).max() < 0.01


def test_rezeroing_removes_a_drifted_bias_when_still_but_never_a_contact():
    rng = np.random.default_rng(5)
    t_ns, f, m, q = _stream(rng)
    drift = np.array([0.6, -0.4, 0.3])  # the bias moved since the payload was identified
    params = ConditioningParams(payload=PAYLOAD, rezero=RezeroParams(enabled=True))
    c = Conditioner(params)
    F, _ = c.condition(t_ns, f + drift, m, q)
    assert c.rezeroed >= 1
    # Before the first still block ends the drift is there; at the end it is gone, also
    # after the rotation (it was re-zeroed as a bias fixed to the sensor, in its frame).
    assert np.linalg.norm(F[:400].mean(axis=0) - drift) < 0.05
    assert np.linalg.norm(F[-500:].mean(axis=0)) < 0.05
    # A still contact of 3 N is larger than max_force: never zeroed away.
    c2 = Conditioner(params)
    F2, _ = c2.condition(t_ns, f + np.array([0.0, 0.0, 3.0]), m, q)
    assert c2.rezeroed == 0 and abs(F2[-500:, 2].mean() - 3.0) < 0.05


def test_still_blocks_find_the_still_poses_and_merge_them():
    rng = np.random.default_rng(6)
    t_ns, f, m, q = _stream(rng)
    blocks = merge_still_blocks(still_blocks(t_ns * 1e-9, f, m, q))
    # Still before and after the turn; the turn (0.6 rad/s) itself is never still.
    assert len(blocks) == 2
    # (within max_angle_deg = 2 degrees of the turn: 58 ms at 0.6 rad/s)
    assert blocks[0].end <= 2.06 and blocks[1].start >= 3.94
