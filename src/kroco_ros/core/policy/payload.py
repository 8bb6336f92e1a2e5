"""Dynamic (inertial) compensation of a held payload, on top of the graph's gravity
compensation and low-pass (`core/conditioning/`), force-domain LfD paper Sec. 2:
compensate the box's mass dynamically so that the teacher feels only the ball.

A rigid payload of mass m, centre of mass c (tool/pose frame) and inertia I_c (about c,
tool frame) exerts on the sensor (Newton-Euler, moments about the sensor point, base
frame, gravity g):
    F_p = m (g - a_c)
    M_p = r x F_p - (I alpha + omega x I omega),  r = R c,  I = R I_c R^T
with a_c = a + alpha x r + omega x (omega x r). The static part (m g, r x m g) and the
sensor bias are `conditioning.Payload`'s; the rest is the dynamic part here. The
kinematics (omega, alpha, a) come from the sensor pose stream by backward differences,
so only what a driver publishes (wrench and pose) is needed.
"""

from __future__ import annotations

import math

import numpy as np

from ..conditioning import Payload
from ..geometry import quat_to_matrix


def inertial_wrench(
    payload: Payload, inertia: np.ndarray, R, omega, alpha, accel
) -> tuple[np.ndarray, np.ndarray]:
    """The dynamic part of what the payload exerts on the sensor (base frame, moments
    about the sensor): -m a_c and r x (-m a_c) - (I alpha + omega x I omega)."""
    r = R @ np.asarray(payload.com, dtype=float)
    a_c = accel + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))
    f = -payload.mass * a_c
    inertia_w = R @ inertia @ R.T
    m = np.cross(r, f) - (inertia_w @ alpha + np.cross(omega, inertia_w @ omega))
    return f, m


def tared(payload: Payload, force, torque, orientation_xyzw) -> Payload:
    """`payload` with the sensor bias from one reading of the payload alone at rest."""
    R = quat_to_matrix(np.asarray(orientation_xyzw, dtype=float))
    f0, m0 = payload.with_bias((0, 0, 0), (0, 0, 0)).wrench(orientation_xyzw)
    # The bias is fixed to the sensor (tool frame): rotate the residual into it.
    bf = R.T @ (np.asarray(force, dtype=float) - f0)
    bm = R.T @ (np.asarray(torque, dtype=float) - m0)
    return payload.with_bias(bf.tolist(), bm.tolist())


class PayloadCompensator:
    """Streaming compensation: raw wrench and sensor pose in, interaction wrench out.

    Gravity and bias by `conditioning.Payload.subtract`; with `dynamic`, the inertial
    terms too, from the pose stream.
    """

    def __init__(self, payload: Payload, inertia, dynamic: bool = True):
        self.payload = payload
        self.inertia = np.asarray(inertia, dtype=float)
        self._inertia_rows = tuple(tuple(float(v) for v in row) for row in self.inertia)
        self.dynamic = dynamic
        self.reset()

    def reset(self) -> None:
        self._t: int | None = None  # the previous sample's stamp [ns], rotation and position
        self._R: tuple | None = None  # rows of the rotation matrix
        self._p: tuple | None = None
        self._v = (0.0, 0.0, 0.0)
        self._omega = (0.0, 0.0, 0.0)

    def __call__(self, t_ns: int, force, torque, orientation_xyzw, position=None):
        """(force, torque) without bias and payload: the conditioning hook's signature,
        plus the sensor position when it is known (else its linear acceleration counts 0).

        The same as `inertial_wrench` on the backward-difference kinematics, in plain
        floats: at 1 kHz numpy's per-call cost on 3-vectors (np.cross alone about 10 us a
        call, five calls a sample) was most of a sample's time."""
        f, m = self.payload.subtract(force, torque, orientation_xyzw)
        if not self.dynamic:
            return f, m
        R = _matrix(orientation_xyzw)
        p = None if position is None else tuple(float(v) for v in position)
        omega = alpha = accel = (0.0, 0.0, 0.0)
        if self._t is not None and self._R is not None and t_ns > self._t:
            inv_dt = 1.0 / ((t_ns - self._t) * 1e-9)
            omega = _scaled(_rotvec(_mul_t(R, self._R)), inv_dt)
            alpha = _scaled(_sub(omega, self._omega), inv_dt)
            if p is not None and self._p is not None:
                v = _scaled(_sub(p, self._p), inv_dt)
                accel = _scaled(_sub(v, self._v), inv_dt)
                self._v = v
            self._omega = omega
        self._t, self._R, self._p = t_ns, R, p
        fd, md = self._inertial(R, omega, alpha, accel)
        return f - np.array(fd), m - np.array(md)

    def _inertial(self, R, omega, alpha, accel):
        """`inertial_wrench` in floats (R a row-major 3x3 of tuples)."""
        mass = self.payload.mass
        r = _apply(R, self.payload.com)
        a_c = _add(_add(accel, _cross(alpha, r)), _cross(omega, _cross(omega, r)))
        f = _scaled(a_c, -mass)
        # I = R I_c R^T applied to a vector u: R (I_c (R^T u)).
        I_c = self._inertia_rows

        def inertia_w(u):
            return _apply(R, _apply(I_c, _apply_t(R, u)))

        m = _sub(_cross(r, f), _add(inertia_w(alpha), _cross(omega, inertia_w(omega))))
        return f, m


def _matrix(q) -> tuple:
    """Rows of the rotation matrix of a quaternion (x y z w), normalised first."""
    x, y, z, w = (float(v) for v in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def _apply(M, u) -> tuple:
    return tuple(r[0] * u[0] + r[1] * u[1] + r[2] * u[2] for r in M)


def _apply_t(M, u) -> tuple:
    return tuple(M[0][j] * u[0] + M[1][j] * u[1] + M[2][j] * u[2] for j in range(3))


def _mul_t(A, B) -> tuple:
    """A B^T (rows)."""
    return tuple(tuple(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] for b in B) for a in A)


def _rotvec(R) -> tuple:
    """`geometry.matrix_to_rotvec` in floats."""
    c = min(1.0, max(-1.0, (R[0][0] + R[1][1] + R[2][2] - 1.0) / 2.0))
    angle = math.acos(c)
    v = (R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1])
    s = math.sin(angle)
    return _scaled(v, 0.5 if s < 1e-9 else angle / (2.0 * s))


def _cross(a, b) -> tuple:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(a, b) -> tuple:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a, b) -> tuple:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _scaled(a, k: float) -> tuple:
    return (a[0] * k, a[1] * k, a[2] * k)
