"""Samples of the teaching stream as arrays: the one data type every part shares.

A sample is the paper's x_t = [p, o, w, g, h] (Sec. IV-A) plus its time: position p (3),
orientation quaternion o (x y z w), wrench w = [f, m] in the base frame, gripper finger
distance g (0 open .. 1 closed) and grasp status h (-1 no object, 0 moving, 1 holding).
The KROCO dataset stores the same 15 columns, in that order, without the time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: KROCO's column layout (SIM_NOTES / CONTRACT "Data files").
KROCO_COLUMNS: tuple[str, ...] = (
    'x',
    'y',
    'z',
    'qx',
    'qy',
    'qz',
    'qw',
    'fx',
    'fy',
    'fz',
    'mx',
    'my',
    'mz',
    'gripper_width',
    'grasp_status',
)
KROCO_RATE_HZ = 50.0
#: GripperState.UNKNOWN: no gripper source, or one that cannot tell; the width is then NaN.
GRASP_UNKNOWN = -2


@dataclass(frozen=True)
class Samples:
    """N consecutive samples. `t` is in seconds (absolute or relative, as the caller keeps it)."""

    t: np.ndarray  # (N,)
    position: np.ndarray  # (N, 3) [m]
    orientation: np.ndarray  # (N, 4) x y z w
    force: np.ndarray  # (N, 3) [N]
    torque: np.ndarray  # (N, 3) [Nm]
    gripper_width: np.ndarray  # (N,)
    grasp_status: np.ndarray  # (N,) int8

    def __post_init__(self) -> None:
        n = len(self.t)
        shapes = {
            'position': (n, 3),
            'orientation': (n, 4),
            'force': (n, 3),
            'torque': (n, 3),
            'gripper_width': (n,),
            'grasp_status': (n,),
        }
        for name, shape in shapes.items():
            got = np.shape(getattr(self, name))
            if got != shape:
                raise ValueError(f'Samples.{name} has shape {got}, expected {shape}')

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    def slice(self, start: int, stop: int) -> Samples:
        """Samples [start, stop)."""
        return Samples(*(getattr(self, f)[start:stop] for f in _FIELDS))

    @classmethod
    def from_kroco(
        cls, rows: np.ndarray, rate_hz: float = KROCO_RATE_HZ, t0: float = 0.0
    ) -> Samples:
        """Samples from a KROCO N x 15 array sampled at `rate_hz`."""
        rows = np.asarray(rows, dtype=np.float64)
        if rows.ndim != 2 or rows.shape[1] != 15:
            raise ValueError(f'a KROCO array is N x 15, got shape {rows.shape}')
        t = t0 + np.arange(len(rows)) / rate_hz
        return cls(
            t,
            rows[:, 0:3],
            rows[:, 3:7],
            rows[:, 7:10],
            rows[:, 10:13],
            rows[:, 13].copy(),
            np.rint(rows[:, 14]).astype(np.int8),
        )

    def to_kroco(self) -> np.ndarray:
        """The KROCO N x 15 array (times dropped)."""
        return np.column_stack(
            [
                self.position,
                self.orientation,
                self.force,
                self.torque,
                self.gripper_width,
                self.grasp_status.astype(np.float64),
            ]
        ).astype(np.float64)

    @classmethod
    def concatenate(cls, parts: list[Samples]) -> Samples:
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in _FIELDS))

    def finite_mask(self) -> np.ndarray:
        """True for samples whose every value is finite."""
        ok = np.isfinite(self.t)
        for f in ('position', 'orientation', 'force', 'torque'):
            ok &= np.isfinite(getattr(self, f)).all(axis=1)
        # A NaN width is legal where the grasp is UNKNOWN (no gripper source).
        return ok & (np.isfinite(self.gripper_width) | (self.grasp_status == GRASP_UNKNOWN))


_FIELDS = ('t', 'position', 'orientation', 'force', 'torque', 'gripper_width', 'grasp_status')


def resample(samples: Samples, rate_hz: float) -> Samples:
    """The samples on a uniform grid at `rate_hz` starting at the first sample.

    Each grid point is the mean of the samples within half a period of it (a box filter,
    so downsampling a 1 kHz stream to 50 Hz also averages its noise away); grid points
    with no sample nearby are interpolated linearly. Quaternions are averaged
    component-wise after aligning their signs, then renormalised; the grasp status is
    taken from the nearest sample. Used wherever data of one rate must look like data
    of another (KROCO files are 50 Hz; the live driver runs up to 1 kHz).
    """
    n = len(samples)
    if n == 0:
        return samples
    t = samples.t
    period = 1.0 / rate_hz
    m = int(np.floor((t[-1] - t[0]) / period + 1e-9)) + 1
    grid = t[0] + np.arange(m) * period
    q = samples.orientation.copy()
    flip = np.einsum('ij,j->i', q, q[0]) < 0  # q and -q are the same rotation
    q[flip] *= -1
    cont = np.column_stack(
        [samples.position, q, samples.force, samples.torque, samples.gripper_width]
    )
    # Bin i collects the samples with |t - grid_i| < period / 2.
    b = np.rint((t - t[0]) / period).astype(np.int64)
    b = np.clip(b, 0, m - 1)
    sums = np.zeros((m, cont.shape[1]))
    np.add.at(sums, b, cont)
    counts = np.bincount(b, minlength=m).astype(np.float64)
    filled = counts > 0
    out = np.empty_like(sums)
    out[filled] = sums[filled] / counts[filled, None]
    if not filled.all():
        for j in range(cont.shape[1]):
            out[~filled, j] = np.interp(grid[~filled], t, cont[:, j])
    quat = out[:, 3:7]
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    nearest = np.clip(np.searchsorted(t, grid), 0, n - 1)
    left = np.clip(nearest - 1, 0, n - 1)
    nearest = np.where(np.abs(t[left] - grid) <= np.abs(t[nearest] - grid), left, nearest)
    return Samples(
        grid,
        out[:, 0:3],
        quat,
        out[:, 7:10],
        out[:, 10:13],
        out[:, 13],
        samples.grasp_status[nearest].astype(np.int8),
    )
