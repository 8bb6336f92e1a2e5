"""The wrench's frame and moment reference point, from the pose and the join's parameters.

Frames (there is no tf2 wheel: the pose and parameters are the frame source): the
wrench is in the base frame already, or, with `wrench_frame='sensor'`, in the sensor's
frame, fixed on the tool at `sensor_position`/`sensor_orientation` in the TCP frame the
pose describes. It is then rotated into the base frame and its moment moved to the TCP:
f' = R f, m' = R m + r x R f, with R = R_pose R_sensor and r = R_pose p_sensor, the
lever from the TCP to the sensor origin. `wrench_sign` -1 flips drivers that report the
wrench the robot exerts instead of the one it feels (the contract's convention).

The moment reference point: a model is trained with moments about one point, and the
simulator (so the shipped dataset and default model) measures them about the wrist flange
(0-5 cm behind it), not the TCP. `moment_point` (in the TCP frame; default the TCP
itself) moves the moment from the TCP to that point: m'' = m' - r_p x f', with
r_p = R_pose p_point. A base-frame wrench is taken to be about the TCP (franka's estimate
is about its stiffness frame, the TCP by default). docs/real_arms.md.

Plain tuples of floats: the stream runs this on every sample at up to 1 kHz.
"""

from __future__ import annotations

import numpy as np

from ..geometry import quat_mul_f, rotate_f
from .join import JoinParams


class WrenchFrame:
    """A wrench as the join's parameters say it comes, in the base frame about the
    `moment_point`. `needed` is false when that changes nothing (a base-frame wrench
    about the TCP, its sign as the contract's)."""

    def __init__(self, join: JoinParams):
        self.join = join
        self._sensor = join.wrench_frame == 'sensor'
        self._sign = join.wrench_sign
        self._move = any(x != 0.0 for x in join.moment_point)
        self.needed = self._sensor or self._sign != 1.0 or self._move
        so = tuple(join.sensor_orientation)
        # The sensor's mounting rotation, None where it is the TCP's own (the common case):
        # then a sample costs two rotations, not three and a quaternion product.
        self._mount = None if so == (0.0, 0.0, 0.0, 1.0) else so

    def to_base(self, force, torque, orientation) -> tuple[tuple, tuple]:
        """(force, torque) in the base frame about the moment point; `orientation` is the
        TCP's (x y z w)."""
        s = self._sign
        f = (s * force[0], s * force[1], s * force[2])
        m = (s * torque[0], s * torque[1], s * torque[2])
        j = self.join
        if self._sensor:
            # In the TCP frame first (the mounting rotation, then the moment moved from the
            # sensor point to the TCP), then one rotation of each into the base frame.
            if self._mount is not None:
                f, m = rotate_f(self._mount, f), rotate_f(self._mount, m)
            m = _add_cross(m, j.sensor_position, f, 1.0)
            f, m = rotate_f(orientation, f), rotate_f(orientation, m)
        if self._move:
            m = _add_cross(m, rotate_f(orientation, j.moment_point), f, -1.0)  # to the point
        return f, m


def sensor_to_base(force, torque, orientation, join: JoinParams) -> tuple[np.ndarray, np.ndarray]:
    """A sensor-frame wrench in the base frame, its moment about the join's
    `moment_point` (the TCP by default), as the join does (for tests and tools;
    `orientation` is the TCP's, x y z w)."""
    f, m = WrenchFrame(join).to_base(tuple(force), tuple(torque), tuple(orientation))
    return np.array(f), np.array(m)


def base_to_sensor(force, torque, orientation, join: JoinParams) -> tuple[tuple, tuple]:
    """The inverse of `sensor_to_base`: what a sensor mounted as `join` says it measures
    when the base-frame wrench about the join's `moment_point` is (force, torque) (for
    simulating one)."""
    m_tcp = _add_cross(torque, rotate_f(orientation, join.moment_point), force, 1.0)
    m = _add_cross(m_tcp, rotate_f(orientation, join.sensor_position), force, -1.0)
    q = quat_mul_f(orientation, join.sensor_orientation)
    qi = (-q[0], -q[1], -q[2], q[3])
    s = join.wrench_sign
    f_s, m_s = rotate_f(qi, force), rotate_f(qi, m)
    return tuple(s * x for x in f_s), tuple(s * x for x in m_s)


def _add_cross(m, r, f, sign: float) -> tuple[float, float, float]:
    """m + sign * (r x f)."""
    return (
        m[0] + sign * (r[1] * f[2] - r[2] * f[1]),
        m[1] + sign * (r[2] * f[0] - r[0] * f[2]),
        m[2] + sign * (r[0] * f[1] - r[1] * f[0]),
    )
