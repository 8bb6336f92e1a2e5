"""core.geometry: both forms of each rotation function agree with each other and with
SciPy's Rotation, an independent implementation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kroco_ros.core import geometry as G


@pytest.fixture
def rotations():
    rng = np.random.default_rng(7)
    q = rng.normal(size=(50, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_product_and_conjugate_match_scipy(rotations):
    a, b = rotations[:25], rotations[25:]
    ours = G.quat_mul(a, b)
    ref = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat()
    assert np.allclose(np.sign(ours[:, 3:]) * ours, np.sign(ref[:, 3:]) * ref, atol=1e-12)
    ident = G.quat_mul(a, G.quat_conj(a))
    assert np.allclose(np.abs(ident), [0, 0, 0, 1], atol=1e-12)
    for x, y in zip(a, b):
        assert np.allclose(G.quat_mul_f(tuple(x), tuple(y)), G.quat_mul(x, y), atol=1e-15)


def test_matrices_rotation_and_rotation_vectors_match_scipy(rotations):
    R = Rotation.from_quat(rotations)
    assert np.allclose(G.quat_to_matrix(rotations), R.as_matrix(), atol=1e-12)
    assert np.allclose(G.quat_to_matrix(3.0 * rotations), R.as_matrix(), atol=1e-12)
    v = np.random.default_rng(1).normal(size=(50, 3))
    assert np.allclose(G.rotate(rotations, v), R.apply(v), atol=1e-12)
    for q, x in zip(rotations, v):
        assert np.allclose(G.rotate_f(tuple(q), tuple(x)), R.__class__.from_quat(q).apply(x))
        assert np.allclose(G.quat_to_matrix_f(tuple(q)), G.quat_to_matrix(q), atol=1e-15)
    rv = R.as_rotvec()
    assert np.allclose(G.rotvec_to_matrix(rv), R.as_matrix(), atol=1e-12)
    q = G.rotvec_to_quat(rv)
    assert np.allclose(G.quat_to_matrix(q), R.as_matrix(), atol=1e-12)
    for m, r in zip(R.as_matrix(), rv):
        assert np.allclose(G.matrix_to_rotvec(m), r, atol=1e-9)
    assert np.allclose(G.axis_angle_quat([0, 0, 2.0], np.pi / 2), [0, 0, 2**-0.5, 2**-0.5])
    assert np.allclose(G.rotvec_to_quat(np.zeros(3)), [0, 0, 0, 1])


def test_rotation_between_and_slerp(rotations):
    for q0, q1 in zip(rotations[:25], rotations[25:]):
        rv = G.rotvec_between(q0, q1)
        ref = (Rotation.from_quat(q1) * Rotation.from_quat(q0).inv()).as_rotvec()
        assert np.allclose(rv, ref, atol=1e-9)
        assert np.linalg.norm(rv) <= np.pi + 1e-12  # the short way round
        half = G.slerp(q0, q1, 0.5)
        ang = np.linalg.norm(G.rotvec_between(q0, half))
        assert ang == pytest.approx(np.linalg.norm(rv) / 2, abs=1e-9)
        assert np.allclose(np.abs(G.slerp(q0, q1, 1.0) @ q1), 1.0)
    q = rotations[0]
    assert np.allclose(G.rotvec_between(q, q), 0.0, atol=1e-15)


def test_slerp_interpolates_the_rotation_angle_linearly():
    def yaw(a):
        return tuple(Rotation.from_rotvec([0.0, 0.0, a]).as_quat())

    q = G.slerp_f(yaw(0.2), yaw(1.4), 0.25)
    assert q == pytest.approx(yaw(0.5))
    # q and -q are one rotation: the short way round
    q = G.slerp_f(yaw(0.2), tuple(-x for x in yaw(0.6)), 0.5)
    assert abs(q[3]) == pytest.approx(math.cos(0.2), abs=1e-12)


def test_cross_f_is_np_cross_bit_for_bit():
    # The simulator's moment arms (sim/teaching/parts.py, sensor.py) rely on it: the
    # shipped dataset is reproduced bit for bit.
    rng = np.random.default_rng(3)
    a = rng.normal(size=(2000, 3)) * 10.0 ** rng.uniform(-8, 3, (2000, 3))
    b = rng.normal(size=(2000, 3)) * 10.0 ** rng.uniform(-8, 3, (2000, 3))
    b[::3, :2] = -0.0  # a weight: signed zeros across it
    a[::5, 1] = 0.0
    for x, y in zip(a, b):
        assert np.array(G.cross_f(x.tolist(), y.tolist())).tobytes() == np.cross(x, y).tobytes()
