"""Rotations, in one place: unit quaternions in x y z w order (ROS's and PyBullet's),
rotation matrices and rotation vectors.

Two forms of the same maths:
- the array functions take numpy arrays, one rotation (4,) or many (..., 4) at once;
- the `_f` functions take and return plain tuples of floats, for the per-sample loops of
  the stream join and the simulator's physics steps, where one numpy call costs more than
  the arithmetic it does. `rotvec_between` and `slerp` hand plain floats to them too:
  numpy's scalars hold the same values and give the same bits, only slower.
tests/core/test_geometry.py holds the two forms equal, and each to an independent
construction (Rodrigues' formula, SciPy's Rotation). `cross_f`, the moment arm's cross
product in plain floats, is bit-equal to np.cross (the same products in its order).
"""

from __future__ import annotations

import math

import numpy as np

# ------------------------------------------------------------------------------ arrays


def quat_mul(a, b) -> np.ndarray:
    """Hamilton product a * b of quaternions (..., 4), broadcast."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        (
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ),
        -1,
    )


def quat_conj(q) -> np.ndarray:
    """The conjugate (the inverse, for a unit quaternion) of quaternions (..., 4)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([-q[..., :3], q[..., 3:]], axis=-1)


def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4), normalised first."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def rotate(q, v) -> np.ndarray:
    """Vectors (..., 3) rotated by unit quaternions (..., 4), broadcast."""
    return np.einsum('...ij,...j->...i', quat_to_matrix(q), np.asarray(v, dtype=float))


def rotvec_to_quat(v) -> np.ndarray:
    """Unit quaternions (..., 4) of rotation vectors (..., 3) (axis times angle [rad])."""
    v = np.asarray(v, dtype=float)
    th = np.linalg.norm(v, axis=-1, keepdims=True)
    k = v / np.where(th > 0, th, 1.0)
    return np.concatenate([k * np.sin(th / 2), np.cos(th / 2)], axis=-1)


def axis_angle_quat(axis, angle: float) -> np.ndarray:
    """The unit quaternion of a turn by `angle` [rad] about `axis` (any length but 0)."""
    axis = np.asarray(axis, dtype=float)
    return rotvec_to_quat(axis / np.linalg.norm(axis) * angle)


def rotvec_to_matrix(v) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors (..., 3) (Rodrigues' formula)."""
    v = np.asarray(v, dtype=float)
    th = np.linalg.norm(v, axis=-1)
    k = v / np.where(th > 0, th, 1.0)[..., None]
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
    s, c = np.sin(th)[..., None, None], np.cos(th)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def matrix_to_rotvec(R) -> np.ndarray:
    """The rotation vector (3,) of one rotation matrix (3, 3), for angles below pi."""
    R = np.asarray(R, dtype=float)
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = np.sin(angle)
    if s < 1e-9:
        return 0.5 * v
    return angle / (2.0 * s) * v


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """The unit quaternion (x y z w, w >= 0) of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=np.float64)
    tr = float(np.trace(R))
    diag = [tr, R[0, 0], R[1, 1], R[2, 2]]
    k = int(np.argmax(diag))
    if k == 0:
        w = 0.5 * np.sqrt(1.0 + tr)
        q = [
            (R[2, 1] - R[1, 2]) / (4 * w),
            (R[0, 2] - R[2, 0]) / (4 * w),
            (R[1, 0] - R[0, 1]) / (4 * w),
            w,
        ]
    else:
        i = k - 1
        j, m = (i + 1) % 3, (i + 2) % 3
        r = 0.5 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[m, m])
        q = [0.0, 0.0, 0.0, (R[m, j] - R[j, m]) / (4 * r)]
        q[i] = r
        q[j] = (R[j, i] + R[i, j]) / (4 * r)
        q[m] = (R[m, i] + R[i, m]) / (4 * r)
    out = np.array(q, dtype=np.float64)
    out /= np.linalg.norm(out)
    return -out if out[3] < 0 else out


def rotvec_between(q0, q1) -> np.ndarray:
    """The rotation vector (3,) that turns orientation q0 into q1 (world frame), the short
    way round."""
    return np.array(rotvec_between_f(_floats(q0), _floats(q1)))


def slerp(q0, q1, s: float) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions (4,), the short way round."""
    return np.array(slerp_f(_floats(q0), _floats(q1), float(s)))


def _floats(q) -> tuple[float, ...]:
    """One quaternion as plain floats for the `_f` functions: the same values (and so the
    same arithmetic) as numpy's scalars, at a fraction of their cost per operation."""
    return tuple(np.asarray(q, dtype=float).tolist())


# --------------------------------------------------------------- tuples of floats


def quat_mul_f(a, b) -> tuple[float, float, float, float]:
    """`quat_mul` of two quaternions given as 4 floats."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_to_matrix_f(q) -> tuple[tuple[float, float, float], ...]:
    """`quat_to_matrix` of one unit quaternion (4 floats), as three rows of 3 floats, not
    normalised again: for quaternions unit by construction (the simulator's), where
    normalising anew would only move the last bits, which contact physics amplifies."""
    x, y, z, w = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def rotvec_between_f(q0, q1) -> tuple[float, float, float]:
    """`rotvec_between` of two unit quaternions given as 4 floats."""
    x0, y0, z0, w0 = q0
    x, y, z, w = quat_mul_f(q1, (-x0, -y0, -z0, w0))
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z)  # the first-order limit
    k = 2.0 * math.atan2(s, w) / s
    return (k * x, k * y, k * z)


def rotate_f(q, v) -> tuple[float, float, float]:
    """`rotate` of one vector (3 floats) by one unit quaternion (4 floats)."""
    x, y, z, w = q
    vx, vy, vz = v
    # t = 2 q_vec x v; v' = v + w t + q_vec x t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + y * tz - z * ty,
        vy + w * ty + z * tx - x * tz,
        vz + w * tz + x * ty - y * tx,
    )


def slerp_f(q0, q1, a: float) -> tuple[float, float, float, float]:
    """Spherical linear interpolation of unit quaternions (4 floats each), the short way
    round, renormalised."""
    d = q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3]
    if d < 0.0:
        q1, d = (-q1[0], -q1[1], -q1[2], -q1[3]), -d
    if d > 0.9995:  # nearly the same: linear, renormalised (slerp's limit)
        q = [q0[i] + a * (q1[i] - q0[i]) for i in range(4)]
    else:
        th = math.acos(d)
        s = math.sin(th)
        w0, w1 = math.sin((1.0 - a) * th) / s, math.sin(a * th) / s
        q = [w0 * q0[i] + w1 * q1[i] for i in range(4)]
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def cross_f(a, b) -> tuple[float, float, float]:
    """np.cross of two 3-vectors given as 3 floats each: the products and differences
    numpy's cross computes, in its order (the same bits), without its cost per call."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)
