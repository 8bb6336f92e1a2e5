"""Signal conditioning of the wrench before segmentation (second paper, Sec. III: "filtering
processes"; issue 13 item 4): payload gravity compensation, bias re-zeroing and a causal
low-pass filter, in that order, on every joined sample.

Everything here works on the wrench as the stream hands it on: in the base frame, with
the moment about a point fixed to the tool (the sensor point or the TCP), and the pose's
orientation (TCP to base, x y z w). Quantities fixed to the tool (centre of mass, sensor
bias) are expressed in the pose's frame; a fixed sensor-to-TCP rotation only renames
them, so no frame parameter is needed here.

The model of a still, free wrist sensor carrying a payload of mass m with its centre of
mass c (tool frame), a force bias b_f and a moment bias b_m fixed to the sensor:

    f = m g + R b_f,        m_ = (R c) x (m g) + R b_m

with g the gravity vector in the base frame and R the pose's rotation. Both are linear in
(m, b_f) and in (p = m c, b_m), so a few still poses in different orientations give them
by least squares (`identify_payload`). Compensation subtracts them in whatever
orientation the tool is (`Payload.subtract`).

The filter is a Butterworth low-pass as second-order sections (scipy), run in direct form
II transposed like `scipy.signal.sosfilt`; `LowPassFilter.filter` (offline, arrays) and
`LowPassFilter.step` (streaming) give the same values. It is designed for one nominal
sample rate: jitter of a few percent shifts the cutoff by as much, which is harmless; a
gap of more than `reset_gap` sample periods restarts it at the new sample (steady state,
no transient), so dropouts and pauses do not ring. A rate far from the nominal one is
reported once by `warnings()`.

A compensation identified on a stream the driver already compensates holds only what the
driver left: `Payload.driver_subtracts_payload` records which it was, and
`Conditioner` refuses a file identified the other way, so a payload is never subtracted
twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

STANDARD_GRAVITY = (0.0, 0.0, -9.80665)  # [m/s^2] base frame with z up
PAYLOAD_FILE_VERSION = 1


class PayloadError(ValueError):
    """Still poses that cannot identify a payload, or a payload file that cannot be used."""


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4), x y z w."""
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


# ------------------------------------------------------------------------------ payload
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
        R = rotation_matrices(orientation)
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

        from .atomic import atomic_path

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
    R = rotation_matrices(q)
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


# ---------------------------------------------------------------------------- stillness
@dataclass(frozen=True)
class StillnessParams:
    """When the tool counts as still: over a block of `block_s`, its orientation stays
    within `max_angle_deg` of the block's first and the wrench's standard deviation per
    axis stays under `max_force_std` / `max_torque_std` (the teacher's hand shaking the
    tool or an accelerating payload shows there). Only the orientation is used of the
    pose: moving at constant orientation and speed changes no weight or bias either."""

    block_s: float = 0.5
    max_angle_deg: float = 2.0
    max_force_std: float = 0.5  # [N]
    max_torque_std: float = 0.05  # [Nm]

    def __post_init__(self) -> None:
        if not (self.block_s > 0 and self.max_angle_deg > 0):
            raise ValueError('stillness block_s and max_angle_deg must be positive')


@dataclass(frozen=True)
class StillBlock:
    start: float  # [s] first and last sample time
    end: float
    samples: int
    orientation: np.ndarray  # (4,) the block's first
    force: np.ndarray  # (3,) means over the block
    torque: np.ndarray  # (3,)


class StillnessDetector:
    """Cuts the stream into blocks and reports each block the tool was still through."""

    def __init__(self, params: StillnessParams = StillnessParams()):
        self.params = params
        self._cos_half = math.cos(math.radians(params.max_angle_deg) / 2)
        self._start()

    def _start(self, t=None, q=None) -> None:
        self._t0 = t
        self._q0 = q
        self._n = 0
        self._s = np.zeros(6)
        self._ss = np.zeros(6)
        self._t1 = t

    def push(self, t: float, force, torque, orientation) -> StillBlock | None:
        q = np.asarray(orientation, dtype=np.float64)
        # |<q0, q>| = cos(angle / 2): a block ends where the tool turned too far.
        if self._q0 is None or abs(float(q @ self._q0)) < self._cos_half * (
            np.linalg.norm(q) * np.linalg.norm(self._q0)
        ):
            self._start(t, q)
        w = np.concatenate([np.asarray(force, float), np.asarray(torque, float)])
        self._n += 1
        self._s += w
        self._ss += w * w
        self._t1 = t
        if t - self._t0 < self.params.block_s or self._n < 3:
            return None
        n = self._n
        mean = self._s / n
        std = np.sqrt(np.maximum(self._ss / n - mean * mean, 0.0))
        p = self.params
        block = None
        if np.all(std[:3] <= p.max_force_std) and np.all(std[3:] <= p.max_torque_std):
            block = StillBlock(self._t0, t, n, self._q0.copy(), mean[:3].copy(), mean[3:].copy())
        self._q0 = None
        return block


def still_blocks(t, force, torque, orientation, params: StillnessParams = StillnessParams()):
    """Every still block of a recorded stream (arrays), in order."""
    det = StillnessDetector(params)
    out = []
    for k in range(len(t)):
        b = det.push(float(t[k]), force[k], torque[k], orientation[k])
        if b is not None:
            out.append(b)
    return out


def merge_still_blocks(blocks: list[StillBlock], max_angle_deg: float = 2.0) -> list[StillBlock]:
    """Consecutive still blocks in one orientation as one pose (sample-weighted means)."""
    out: list[StillBlock] = []
    cos_half = math.cos(math.radians(max_angle_deg) / 2)
    for b in blocks:
        if out and abs(float(out[-1].orientation @ b.orientation)) >= cos_half:
            a = out[-1]
            n = a.samples + b.samples
            out[-1] = StillBlock(
                a.start,
                b.end,
                n,
                a.orientation,
                (a.force * a.samples + b.force * b.samples) / n,
                (a.torque * a.samples + b.torque * b.samples) / n,
            )
        else:
            out.append(b)
    return out


# ------------------------------------------------------------------------------- filter
class LowPassFilter:
    """Causal Butterworth low-pass of `order` at `cutoff_hz` for a stream sampled at
    `rate_hz`, on `channels` channels at once (6: a wrench)."""

    def __init__(
        self,
        cutoff_hz: float,
        rate_hz: float,
        order: int = 2,
        channels: int = 6,
        reset_gap: float = 10.0,
    ):
        from scipy.signal import butter, sosfilt_zi

        if not (cutoff_hz > 0 and rate_hz > 0):
            raise ValueError('the low-pass cutoff and the sample rate must be positive')
        if cutoff_hz >= rate_hz / 2:
            raise ValueError(
                f'low-pass cutoff {cutoff_hz:g} Hz must be below half the sample rate '
                f'({rate_hz / 2:g} Hz)'
            )
        if order < 1:
            raise ValueError('the low-pass order must be at least 1')
        self.cutoff_hz, self.rate_hz, self.order = float(cutoff_hz), float(rate_hz), int(order)
        self.channels = int(channels)
        self.sos = butter(self.order, self.cutoff_hz, fs=self.rate_hz, output='sos')
        self._zi = sosfilt_zi(self.sos)  # (sections, 2): steady state for a unit input
        self.reset_gap_s = float(reset_gap) / self.rate_hz
        # Per section: b0 b1 b2 and a1 a2 (a0 = 1), as rows to broadcast over channels.
        self._b = [self.sos[k, :3].copy() for k in range(len(self.sos))]
        self._a = [self.sos[k, 4:].copy() for k in range(len(self.sos))]
        self.reset()

    def reset(self) -> None:
        self._z: np.ndarray | None = None  # (sections, 2, channels) once started
        self._t: float | None = None
        self._dt_sum = 0.0
        self._dt_n = 0
        self._warned = False
        self._warnings: list[str] = []

    def warnings(self) -> list[str]:
        out, self._warnings = self._warnings, []
        return out

    def _restarts(self, t: float | None) -> bool:
        if self._z is None:
            return True
        if t is None or self._t is None:
            return False
        dt = t - self._t
        if dt > self.reset_gap_s:
            return True
        if not self._warned:
            self._dt_sum += dt
            self._dt_n += 1
            if self._dt_n == 200:
                rate = self._dt_n / self._dt_sum if self._dt_sum > 0 else float('inf')
                if abs(rate / self.rate_hz - 1.0) > 0.2:
                    self._warnings.append(
                        f'the wrench arrives at {rate:.0f} Hz but the low-pass filter is '
                        f'designed for {self.rate_hz:g} Hz: its cutoff is off by '
                        f"{rate / self.rate_hz:.2f}x; set the filter rate to the stream's"
                    )
                self._warned = True
        return False

    def step(self, x, t: float | None = None) -> np.ndarray:
        """Filter one sample (channels,); `t` [s] lets a gap restart the filter."""
        x = np.asarray(x, dtype=np.float64)
        if self._restarts(t):
            self._z = self._zi[:, :, None] * x[None, None, :]
        self._t = t
        z = self._z
        assert z is not None  # _restarts is true until it is set
        y = x
        # Direct form II transposed per section, as scipy.signal.sosfilt computes it.
        for k in range(len(self._b)):
            b0, b1, b2 = self._b[k]
            a1, a2 = self._a[k]
            zk = z[k]
            out = b0 * y + zk[0]
            zk[0] = b1 * y - a1 * out + zk[1]
            zk[1] = b2 * y - a2 * out
            y = out
        return y

    def filter(self, X, t=None) -> np.ndarray:
        """Offline: a whole recording (N, channels) from a fresh state; with the sample
        times `t` (N,) it restarts at the same gaps as `step`. Same values as `step`."""
        from scipy.signal import sosfilt

        X = np.asarray(X, dtype=np.float64)
        if len(X) == 0:
            return X.copy()
        starts = [0]
        if t is not None:
            t = np.asarray(t, dtype=np.float64)
            starts += list(np.flatnonzero(np.diff(t) > self.reset_gap_s) + 1)
        out = np.empty_like(X)
        for a, b in zip(starts, [*starts[1:], len(X)]):
            zi = self._zi[:, :, None] * X[a][None, None, :]
            out[a:b], _ = sosfilt(self.sos, X[a:b], axis=0, zi=zi)
        return out


# -------------------------------------------------------------------------- conditioner
@dataclass(frozen=True)
class RezeroParams:
    """Re-zero the bias whenever the tool is still and free: a still block whose
    compensated wrench is under `max_force` / `max_torque` (so it is no contact) moves
    the bias by that residual. Off when `enabled` is false."""

    enabled: bool = False
    stillness: StillnessParams = field(default_factory=StillnessParams)
    max_force: float = 1.0  # [N] a larger residual is taken for a contact, never zeroed
    max_torque: float = 0.1  # [Nm]


@dataclass(frozen=True)
class ConditioningParams:
    """Everything off by default: the conditioner then changes nothing."""

    cutoff_hz: float = 0.0  # low-pass cutoff; 0 = no filter
    rate_hz: float = 0.0  # the wrench's sample rate the filter is designed for
    order: int = 2
    payload: Payload | None = None  # subtract its weight and bias; None = none
    rezero: RezeroParams = field(default_factory=RezeroParams)
    # What the stream does (a profile's parameter); a payload identified the other way is
    # refused, so the driver's payload compensation and ours never add up.
    driver_subtracts_payload: bool = False

    def __post_init__(self) -> None:
        if self.cutoff_hz > 0 and not self.rate_hz > 0:
            raise ValueError('a low-pass cutoff needs the wrench sample rate (filter_rate_hz)')
        p = self.payload
        if p is not None and p.driver_subtracts_payload != self.driver_subtracts_payload:
            said = 'subtracted' if p.driver_subtracts_payload else 'did not subtract'
            now = 'does' if self.driver_subtracts_payload else 'does not'
            raise PayloadError(
                f'the payload was identified on a stream whose driver {said} the payload, '
                f'but this one {now}: its weight would be subtracted '
                f'{"twice" if self.driver_subtracts_payload else "not at all"}; '
                'identify it again on this stream (kroco calibrate-payload)'
            )

    @property
    def active(self) -> bool:
        return self.cutoff_hz > 0 or self.payload is not None or self.rezero.enabled


class Conditioner:
    """The conditioning hook of `core.recognition.stream.StreamSegmenter`: called with every joined
    sample, `conditioner(t_ns, force, torque, orientation_xyzw) -> (force, torque)`.

    Compensation comes first, at each sample's own orientation; the filter then smooths
    the compensated wrench (filtering first would lag the weight behind the rotation).
    Stateful: one Conditioner per stream; `filter_stream` for recorded arrays.
    """

    def __init__(self, params: ConditioningParams = ConditioningParams()):
        self.params = params
        self.payload = params.payload
        self.filter = (
            LowPassFilter(params.cutoff_hz, params.rate_hz, params.order)
            if params.cutoff_hz > 0
            else None
        )
        self.stillness = StillnessDetector(params.rezero.stillness)
        self.rezeroed = 0  # times the bias was re-zeroed
        self._warnings: list[str] = []

    def warnings(self) -> list[str]:
        out, self._warnings = self._warnings, []
        if self.filter is not None:
            out += self.filter.warnings()
        return out

    def __call__(self, t_ns: int, force, torque, orientation_xyzw) -> tuple[np.ndarray, np.ndarray]:
        f = np.asarray(force, dtype=np.float64)
        m = np.asarray(torque, dtype=np.float64)
        if self.payload is not None:
            f, m = self.payload.subtract(f, m, orientation_xyzw)
        t = int(t_ns) * 1e-9
        if self.params.rezero.enabled:
            self._rezero(t, f, m, orientation_xyzw)
        if self.filter is None:
            return f, m
        y = self.filter.step(np.concatenate([f, m]), t)
        return y[:3], y[3:]

    def _rezero(self, t, f, m, q) -> None:
        block = self.stillness.push(t, f, m, q)
        if block is None:
            return
        r = self.params.rezero
        if np.linalg.norm(block.force) > r.max_force or np.linalg.norm(block.torque) > r.max_torque:
            return
        # The residual, fixed to the sensor, joins the bias (tool frame) from now on.
        R = rotation_matrices(block.orientation)
        p = self.payload or Payload(driver_subtracts_payload=self.params.driver_subtracts_payload)
        self.payload = p.with_bias(
            np.asarray(p.force_bias) + R.T @ block.force,
            np.asarray(p.torque_bias) + R.T @ block.torque,
        )
        self.rezeroed += 1

    def condition(self, t_ns, force, torque, orientation) -> tuple[np.ndarray, np.ndarray]:
        """A whole recorded stream (arrays), from a fresh state: the same values as
        calling this conditioner sample by sample (vectorised where nothing re-zeroes)."""
        t_ns = np.asarray(t_ns)
        force = np.asarray(force, dtype=np.float64)
        torque = np.asarray(torque, dtype=np.float64)
        if self.params.rezero.enabled:
            out = [
                self(int(t_ns[k]), force[k], torque[k], orientation[k]) for k in range(len(t_ns))
            ]
            return np.array([o[0] for o in out]).reshape(-1, 3), np.array(
                [o[1] for o in out]
            ).reshape(-1, 3)
        f, m = force, torque
        if self.payload is not None and len(f):
            f, m = self.payload.subtract(f, m, orientation)
        if self.filter is None:
            return f, m
        y = self.filter.filter(np.concatenate([f, m], axis=1), t_ns.astype(np.int64) * 1e-9)
        return y[:, :3], y[:, 3:]


#: The nodes' and commands' parameters of conditioning, with their defaults (all off).
PARAMETERS = {
    'filter_cutoff_hz': 0.0,  # low-pass cutoff [Hz]; 0 = no filter
    'filter_rate_hz': 0.0,  # the wrench's sample rate [Hz] the filter is designed for
    'filter_order': 2,
    'compensate_payload': False,  # subtract the payload of `payload_file`
    'payload_file': '',  # from `kroco calibrate-payload`
    'driver_subtracts_payload': False,  # the driver already subtracts its configured payload
    'rezero_when_still': False,  # re-zero the bias whenever the tool is still and free
}


def conditioning_params(**values) -> ConditioningParams:
    """ConditioningParams from the flat parameters of `PARAMETERS` (unknown names are an
    error); raises ValueError or PayloadError with one readable line."""
    unknown = sorted(set(values) - set(PARAMETERS))
    if unknown:
        raise ValueError(f'unknown conditioning parameter(s): {", ".join(unknown)}')
    v = {**PARAMETERS, **values}
    payload = None
    if v['compensate_payload']:
        if not v['payload_file']:
            raise PayloadError('compensate_payload is set but payload_file is empty')
        payload = Payload.load(v['payload_file'])
    return ConditioningParams(
        cutoff_hz=float(v['filter_cutoff_hz']),
        rate_hz=float(v['filter_rate_hz']),
        order=int(v['filter_order']),
        payload=payload,
        rezero=RezeroParams(enabled=bool(v['rezero_when_still'])),
        driver_subtracts_payload=bool(v['driver_subtracts_payload']),
    )
