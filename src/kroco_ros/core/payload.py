"""Compensation of a held payload's weight and inertia, and a streaming low-pass filter
(force-domain LfD paper Sec. 2: filter the box's vibrations; compensate the box's mass
dynamically so that the teacher feels only the ball).

The payload is a rigid body of mass m, centre of mass c and inertia I_c (about c), both in
the sensor frame. What it exerts on the sensor (Newton-Euler, moments about the sensor
point, base frame, gravity g):
    F_p = m (g - a_c)
    M_p = r x F_p - (I alpha + omega x I omega),  r = R c,  I = R I_c R^T
where a_c = a + alpha x r + omega x (omega x r) is the acceleration of the centre of mass.
The static part (m g, r x m g) is payload gravity compensation; the rest is the dynamic
part. The kinematics (omega, alpha, a) come from the sensor pose stream by backward
differences, so only what a driver publishes (wrench and pose) is needed.

Self-contained for now: the graph's `core/conditioning.py` (low-pass, gravity
compensation, bias) is being written on another branch this session; its filter and
static part are to replace `LowPass` and the static terms here when it lands.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRAVITY = np.array([0.0, 0.0, -9.81])


def quat_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation matrix."""
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = np.sin(angle)
    if s < 1e-9:
        return 0.5 * v
    return angle / (2.0 * s) * v


@dataclass(frozen=True)
class Payload:
    mass: float  # [kg]
    com: np.ndarray  # (3,) centre of mass in the sensor frame [m]
    inertia: np.ndarray  # (3, 3) about the centre of mass, sensor frame [kg m^2]

    def wrench(self, R, omega, alpha, accel, gravity=GRAVITY) -> tuple[np.ndarray, np.ndarray]:
        """What the payload exerts on the sensor (base frame, moments about the sensor)."""
        r = R @ self.com
        a_c = accel + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))
        f = self.mass * (gravity - a_c)
        inertia = R @ self.inertia @ R.T
        m = np.cross(r, f) - (inertia @ alpha + np.cross(omega, inertia @ omega))
        return f, m

    def to_json(self) -> dict:
        return {
            'mass': float(self.mass),
            'com': [float(v) for v in self.com],
            'inertia': [[float(v) for v in row] for row in self.inertia],
        }

    @staticmethod
    def from_json(d: dict) -> Payload:
        return Payload(float(d['mass']), np.array(d['com'], float), np.array(d['inertia'], float))


class PayloadCompensator:
    """Streaming compensation: raw wrench and sensor pose in, interaction wrench out.

    `bias` (6,) is the sensor's offset, found by `tare` (the payload at rest, nothing
    else touching). `dynamic=False` leaves the inertial terms in (gravity only).
    """

    def __init__(self, payload: Payload, bias=None, dynamic: bool = True, gravity=GRAVITY):
        self.payload = payload
        self.bias = np.zeros(6) if bias is None else np.asarray(bias, dtype=float)
        self.dynamic = dynamic
        self.gravity = np.asarray(gravity, dtype=float)
        self.reset()

    def reset(self) -> None:
        self._t = None
        self._R = None
        self._p = None
        self._v = np.zeros(3)
        self._omega = np.zeros(3)

    def tare(self, force, torque, orientation_xyzw) -> None:
        """Bias = reading - the payload's weight at rest."""
        f, m = self.payload.wrench(
            quat_matrix(orientation_xyzw), np.zeros(3), np.zeros(3), np.zeros(3), self.gravity
        )
        self.bias = np.concatenate([np.asarray(force) - f, np.asarray(torque) - m])

    def __call__(self, t_ns: int, force, torque, orientation_xyzw, position=None):
        """(force, torque) with bias and payload removed: the conditioning hook's signature,
        plus the sensor position when it is known (else its linear acceleration counts 0)."""
        R = quat_matrix(orientation_xyzw)
        p = None if position is None else np.asarray(position, dtype=float)
        omega = alpha = accel = np.zeros(3)
        if self.dynamic and self._t is not None and t_ns > self._t:
            dt = (t_ns - self._t) * 1e-9
            omega = _rotvec(R @ self._R.T) / dt
            alpha = (omega - self._omega) / dt
            if p is not None and self._p is not None:
                v = (p - self._p) / dt
                accel = (v - self._v) / dt
                self._v = v
            self._omega = omega
        self._t, self._R, self._p = t_ns, R, p
        f_p, m_p = self.payload.wrench(R, omega, alpha, accel, self.gravity)
        f = np.asarray(force, dtype=float) - self.bias[:3] - f_p
        m = np.asarray(torque, dtype=float) - self.bias[3:] - m_p
        return f, m


class LowPass:
    """Streaming Butterworth low-pass of a vector signal (second-order sections, causal)."""

    def __init__(self, cutoff_hz: float, rate_hz: float, order: int = 2, width: int = 6):
        from scipy.signal import butter, sosfilt_zi

        self.sos = butter(order, cutoff_hz, fs=rate_hz, output='sos')
        self._zi0 = sosfilt_zi(self.sos)
        self.width = width
        self.z = None

    def reset(self) -> None:
        self.z = None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        from scipy.signal import sosfilt

        x = np.asarray(x, dtype=float).reshape(1, -1)
        if self.z is None:  # start settled on the first value: no step response
            self.z = self._zi0[:, :, None] * x[0][None, None, :]
        y, self.z = sosfilt(self.sos, x, axis=0, zi=self.z)
        return y[0]
