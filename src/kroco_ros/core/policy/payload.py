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

import numpy as np

from ..conditioning import Payload
from ..geometry import matrix_to_rotvec, quat_to_matrix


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
        self.dynamic = dynamic
        self.reset()

    def reset(self) -> None:
        self._t: int | None = None  # the previous sample's stamp [ns], rotation and position
        self._R: np.ndarray | None = None
        self._p: np.ndarray | None = None
        self._v = np.zeros(3)
        self._omega = np.zeros(3)

    def __call__(self, t_ns: int, force, torque, orientation_xyzw, position=None):
        """(force, torque) without bias and payload: the conditioning hook's signature,
        plus the sensor position when it is known (else its linear acceleration counts 0)."""
        f, m = self.payload.subtract(force, torque, orientation_xyzw)
        if not self.dynamic:
            return f, m
        R = quat_to_matrix(np.asarray(orientation_xyzw, dtype=float))
        p = None if position is None else np.asarray(position, dtype=float)
        omega = alpha = accel = np.zeros(3)
        if self._t is not None and self._R is not None and t_ns > self._t:
            dt = (t_ns - self._t) * 1e-9
            omega = matrix_to_rotvec(R @ self._R.T) / dt
            alpha = (omega - self._omega) / dt
            if p is not None and self._p is not None:
                v = (p - self._p) / dt
                accel = (v - self._v) / dt
                self._v = v
            self._omega = omega
        self._t, self._R, self._p = t_ns, R, p
        fd, md = inertial_wrench(self.payload, self.inertia, R, omega, alpha, accel)
        return f - fd, m - md
