"""A payload's weight and the sensor's bias: their model, identification and compensation.

The model of a still, free wrist sensor carrying a payload of mass m with its centre of
mass c (tool frame), a force bias b_f and a moment bias b_m fixed to the sensor:

    f = m g + R b_f,        m_ = (R c) x (m g) + R b_m

with g the gravity vector in the base frame and R the pose's rotation. Both are linear in
(m, b_f) and in (p = m c, b_m), so a few still poses in different orientations give them
by least squares (`identify_payload`). Compensation subtracts them in whatever
orientation the tool is (`Payload.subtract`).

A compensation identified on a stream the driver already compensates holds only what the
driver left: `Payload.driver_subtracts_payload` records which it was, and
`ConditioningParams` refuses a file identified the other way, so a payload is never
subtracted twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from ..geometry import quat_to_matrix

STANDARD_GRAVITY = (0.0, 0.0, -9.80665)  # [m/s^2] base frame with z up
PAYLOAD_FILE_VERSION = 1


class PayloadError(ValueError):
    """Still poses that cannot identify a payload, or a payload file that cannot be used."""


@dataclass(frozen=True)
class Payload:
    """What a still, free sensor reads besides contact: a payload's weight and the bias.

    `com` is relative to the point the moments are about, in the pose's (tool) frame.
    """

    mass: float = 0.0  # [kg]
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m] tool frame
    force_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [N] tool frame
    torque_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [Nm] tool frame
    gravity: tuple[float, float, float] = STANDARD_GRAVITY  # [m/s^2] base frame
    driver_subtracts_payload: bool = False  # the stream it was identified on
    # How well the model fitted its poses (identification only; 0 when given by hand).
    poses: int = 0
    residual_force: float = 0.0  # [N] RMS over poses and axes
    residual_torque: float = 0.0  # [Nm]
    note: str = ''

    def __post_init__(self) -> None:
        for name in ('com', 'force_bias', 'torque_bias', 'gravity'):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != 3 or not all(math.isfinite(x) for x in v):
                raise PayloadError(f'payload {name} must be 3 finite numbers, got {v}')
            object.__setattr__(self, name, v)
        if not math.isfinite(float(self.mass)):
            raise PayloadError(f'payload mass must be finite, got {self.mass}')
        object.__setattr__(self, 'mass', float(self.mass))

    def with_bias(self, force_bias, torque_bias) -> Payload:
        d = self.to_dict()
        d['force_bias'], d['torque_bias'] = list(force_bias), list(torque_bias)
        return Payload.from_dict(d)

    def wrench(self, orientation) -> tuple[np.ndarray, np.ndarray]:
        """The payload's weight and the bias as the stream shows them (base frame), for
        one orientation (4,) or many (N, 4)."""
        R = quat_to_matrix(orientation)
        g = np.asarray(self.gravity)
        weight = self.mass * g
        f = weight + R @ np.asarray(self.force_bias)
        m = np.cross(R @ np.asarray(self.com), weight) + R @ np.asarray(self.torque_bias)
        return f, m

    def subtract(self, force, torque, orientation) -> tuple[np.ndarray, np.ndarray]:
        """The wrench without the payload's weight and the bias, for one sample or many."""
        if np.ndim(orientation) == 1:
            return self._subtract_one(force, torque, orientation)
        f, m = self.wrench(orientation)
        return np.asarray(force) - f, np.asarray(torque) - m

    def _subtract_one(self, force, torque, q) -> tuple[np.ndarray, np.ndarray]:
        # The same as `wrench`, in plain floats: numpy's per-call cost on 3-vectors is
        # most of the time at 1 kHz.
        x, y, z, w = (float(v) for v in q)
        s = 2.0 / (x * x + y * y + z * z + w * w)
        R = (
            (1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)),
            (s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)),
            (s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)),
        )
        gx, gy, gz = (self.mass * v for v in self.gravity)
        cx, cy, cz = (sum(r[j] * self.com[j] for j in range(3)) for r in R)
        bf = [sum(r[j] * self.force_bias[j] for j in range(3)) for r in R]
        bm = [sum(r[j] * self.torque_bias[j] for j in range(3)) for r in R]
        f0, f1, f2 = (float(v) for v in force)
        m0, m1, m2 = (float(v) for v in torque)
        return (
            np.array((f0 - gx - bf[0], f1 - gy - bf[1], f2 - gz - bf[2])),
            np.array(
                (
                    m0 - (cy * gz - cz * gy) - bm[0],
                    m1 - (cz * gx - cx * gz) - bm[1],
                    m2 - (cx * gy - cy * gx) - bm[2],
                )
            ),
        )

    # Files: a small YAML document (docs/conditioning.md, "Payload file").
    def to_dict(self) -> dict:
        return {
            'version': PAYLOAD_FILE_VERSION,
            'mass': self.mass,
            'com': list(self.com),
            'force_bias': list(self.force_bias),
            'torque_bias': list(self.torque_bias),
            'gravity': list(self.gravity),
            'driver_subtracts_payload': bool(self.driver_subtracts_payload),
            'poses': int(self.poses),
            'residual_force': float(self.residual_force),
            'residual_torque': float(self.residual_torque),
            'note': str(self.note),
        }

    @classmethod
    def from_dict(cls, d: dict) -> Payload:
        if not isinstance(d, dict):
            raise PayloadError('a payload file holds a mapping (mass, com, force_bias, ...)')
        version = d.get('version', PAYLOAD_FILE_VERSION)
        if version != PAYLOAD_FILE_VERSION:
            raise PayloadError(f'payload file version {version}, expected {PAYLOAD_FILE_VERSION}')
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(d) - known - {'version'})
        if unknown:
            raise PayloadError(f'unknown payload field(s): {", ".join(unknown)}')
        try:
            return cls(**{k: v for k, v in d.items() if k in known})
        except (TypeError, ValueError) as e:
            raise PayloadError(f'bad payload: {e}') from None

    def save(self, path: str | Path) -> None:
        import yaml

        text = (
            '# kroco_ros payload file (docs/conditioning.md): the weight and bias a still,\n'
            '# free wrist sensor reads. com, force_bias, torque_bias in the TCP (pose) frame,\n'
            '# gravity in the base frame; SI units.\n'
        ) + yaml.safe_dump(self.to_dict(), sort_keys=False)
        with atomic_path(path) as tmp:
            Path(tmp).write_text(text)

    @classmethod
    def load(cls, path: str | Path) -> Payload:
        import yaml

        try:
            d = yaml.safe_load(Path(path).read_text())
        except OSError as e:
            raise PayloadError(f'cannot read payload file {path}: {e.strerror}') from None
        except yaml.YAMLError as e:
            raise PayloadError(f'payload file {path} is not YAML: {e}') from None
        return cls.from_dict(d)


def identify_payload(
    orientation,
    force,
    torque,
    gravity=STANDARD_GRAVITY,
    driver_subtracts_payload: bool = False,
    min_mass: float = 0.01,
) -> Payload:
    """Mass, centre of mass and bias from still, free poses by linear least squares.

    orientation (N, 4), force (N, 3), torque (N, 3): one row per still pose (the mean
    over it), base frame. The poses must tilt the tool about two different axes (at
    least three orientations): otherwise a part of the bias cannot be told from the
    weight, and PayloadError says so. Below `min_mass` the centre of mass is meaningless
    and set to 0 (what is left of the moment goes into the bias).
    """
    q = np.asarray(orientation, dtype=np.float64).reshape(-1, 4)
    f = np.asarray(force, dtype=np.float64).reshape(-1, 3)
    m = np.asarray(torque, dtype=np.float64).reshape(-1, 3)
    n = len(q)
    if not (len(f) == len(m) == n):
        raise PayloadError('orientation, force and torque need one row per pose')
    if n < 3:
        raise PayloadError(f'{n} still pose(s); at least 3 in different orientations are needed')
    R = quat_to_matrix(q)
    g = np.asarray(gravity, dtype=np.float64)
    # f_i = m g + R_i b_f
    A_f = np.concatenate([np.broadcast_to(g, (n, 3))[:, :, None], R], axis=2).reshape(3 * n, 4)
    # m_i = (R_i p) x (m g) + R_i b_m = -[g]x R_i p + R_i b_m, with p = m c
    gx = np.array([[0.0, -g[2], g[1]], [g[2], 0.0, -g[0]], [-g[1], g[0], 0.0]])
    A_m = np.concatenate([-gx @ R, R], axis=2).reshape(3 * n, 6)
    for A, what in ((A_f, 'force'), (A_m, 'moment')):
        s = np.linalg.svd(A, compute_uv=False)
        if s[-1] < 1e-3 * s[0]:
            raise PayloadError(
                f'the {n} still poses do not tell the weight from the bias ({what} part '
                'is singular): hold the tool still in at least 3 orientations, tilted by '
                'some 30 degrees or more about two different axes'
            )
    x_f, *_ = np.linalg.lstsq(A_f, f.reshape(-1), rcond=None)
    x_m, *_ = np.linalg.lstsq(A_m, m.reshape(-1), rcond=None)
    mass, b_f = float(x_f[0]), x_f[1:]
    p, b_m = x_m[:3], x_m[3:]
    res_f = float(np.sqrt(np.mean((A_f @ x_f - f.reshape(-1)) ** 2)))
    res_m = float(np.sqrt(np.mean((A_m @ x_m - m.reshape(-1)) ** 2)))
    com = p / mass if abs(mass) >= min_mass else np.zeros(3)
    return Payload(
        mass,
        tuple(com),
        tuple(b_f),
        tuple(b_m),
        tuple(g),
        driver_subtracts_payload,
        n,
        res_f,
        res_m,
    )
