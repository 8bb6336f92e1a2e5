"""Samples of the teaching stream as arrays: the one data type every part shares.

A sample is the paper's x_t = [p, o, w, g, h] (Sec. IV-A) plus its time: position p (3),
orientation quaternion o (x y z w), wrench w = [f, m] in the base frame, gripper finger
distance g (0 open .. 1 closed) and grasp status h (-1 no object, 0 moving, 1 holding).
The KROCO dataset stores the same 15 columns, in that order, without the time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: KROCO's column layout (docs/contract.md "Data files"; docs/simulation.md "KROCO").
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
        return Samples(*(getattr(self, f)[start:stop] for f in SAMPLE_FIELDS))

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
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in SAMPLE_FIELDS))

    @classmethod
    def of(cls, records) -> Samples:
        """Samples from a sequence of one-sample records (anything with the attributes of
        SAMPLE_FIELDS, e.g. the simulator's Sample), in their order."""
        cols = {f: np.array([getattr(r, f) for r in records]) for f in SAMPLE_FIELDS}
        cols['grasp_status'] = cols['grasp_status'].astype(np.int8)
        return cls(**cols)

    def finite_mask(self) -> np.ndarray:
        """True for samples whose every value is finite."""
        ok = np.isfinite(self.t)
        for f in ('position', 'orientation', 'force', 'torque'):
            ok &= np.isfinite(getattr(self, f)).all(axis=1)
        # A NaN width is legal where the grasp is UNKNOWN (no gripper source).
        return ok & (np.isfinite(self.gripper_width) | (self.grasp_status == GRASP_UNKNOWN))

    def all_finite(self, skip: tuple[str, ...] = ()) -> bool:
        """finite_mask().all(), without building the per-sample mask (a label only needs
        the verdict): one whole-array check per field instead of row-wise reductions along
        the short axis, 45 against 550 us for a 10 s window at 1 kHz. `skip`: fields the
        caller has checked otherwise (the gripper is always checked)."""
        for f in ('t', 'position', 'orientation', 'force', 'torque'):
            if f not in skip and not np.isfinite(getattr(self, f)).all():
                return False
        g = np.isfinite(self.gripper_width)
        # A NaN width is legal where the grasp is UNKNOWN (no gripper source).
        return bool(g.all() or (g | (self.grasp_status == GRASP_UNKNOWN)).all())


#: The fields of Samples, in their order (what one sample carries, time first).
SAMPLE_FIELDS = ('t', 'position', 'orientation', 'force', 'torque', 'gripper_width', 'grasp_status')


#: The most grid points `resample_arrays` lays out: 1 h at 50 Hz, far beyond the
#: segmenter's longest window (max_window_s, 60 s by default).
MAX_GRID_POINTS = 180_000


def resample_arrays(
    window: Samples, rate_hz: float, with_gripper: bool = False
) -> tuple[np.ndarray, ...]:
    """The one resampler: bin-average a window onto a grid of `rate_hz` starting at its
    first sample. Live labelling (features), stored corrections and datasets all go
    through it, so a window resampled once and again lies on the same grid with the same
    values (resampling is idempotent: a window already on the grid is returned as is).

    Bin k is centred at t0 + k/rate_hz and holds the samples with t - t0 in
    [(k - 1/2) dt, (k + 1/2) dt); the grid has round(duration / dt) + 1 points and the last
    bin also takes the samples after its end. It is a box filter, so downsampling a 1 kHz
    stream to 50 Hz averages its noise away. t is sorted, so the bins are runs found by
    bisection and summed with `reduceat`: O(K log N) and inside the < 1 ms budget of one
    label for a 10 s window at 1 kHz. Bins no sample falls into (dropouts) are filled by
    linear interpolation between their neighbours. Quaternions are averaged component-wise
    and renormalised; a bin whose samples straddle q and -q (the same orientation) is
    averaged again after sign-aligning the window, and the grid itself is made
    sign-continuous.

    Returns (position (K,3), orientation (K,4), force (K,3), torque (K,3)) and, with
    `with_gripper`, also gripper width (K,) (bin mean) and grasp status (K,) (the sample
    nearest each grid point). ValueError for fewer than 2 samples, a non-positive
    duration, or a window shorter than half a period (fewer than 2 grid points).
    """
    t = np.asarray(window.t, dtype=np.float64)
    n = len(t)
    if n < 2:
        raise ValueError(f'a contact window needs at least 2 samples to measure, got {n}')
    duration = t[-1] - t[0]
    if not np.isfinite(duration) or duration <= 0:
        raise ValueError(f'a contact window needs a positive duration, got {duration!r} s')
    dt = 1.0 / rate_hz
    if duration > MAX_GRID_POINTS * dt:
        # The grid grows with the stamps, not with the samples: bound it, so a window of two
        # samples 1e8 s apart is refused instead of allocating 5e9 points.
        raise ValueError(
            f'a contact window of {duration:.6g} s is too long to measure (at most '
            f'{MAX_GRID_POINTS * dt:g} s; the segmenter closes windows at max_window_s)'
        )
    k = int(np.floor(duration / dt + 0.5)) + 1
    if k < 2:
        raise ValueError(
            f'a contact window of {duration * 1e3:.1f} ms is too short to measure '
            f'(needs at least {dt * 500:.0f} ms)'
        )
    q = np.asarray(window.orientation, dtype=np.float64)
    fields = [
        np.asarray(window.position, dtype=np.float64),
        q,
        np.asarray(window.force, dtype=np.float64),
        np.asarray(window.torque, dtype=np.float64),
    ]
    if with_gripper:
        fields.append(np.asarray(window.gripper_width, dtype=np.float64)[:, None])
    starts = None
    if n == k and abs(duration - (k - 1) * dt) < 1e-3 * dt:
        out = fields  # already on the grid (a 50 Hz window)
    else:
        starts = np.searchsorted(t, t[0] + (np.arange(k) - 0.5) * dt)
        starts[0] = 0
        counts = np.diff(np.append(starts, n))
        full = counts > 0
        if not full.all():
            starts, counts = starts[full], counts[full]
        per_bin = counts[:, None]
        out = [np.add.reduceat(x, starts, axis=0) / per_bin for x in fields]
        # A bin whose quaternions straddle q / -q (same orientation) averages to a short
        # vector: sign-align those samples first, then average again.
        if (np.einsum('ij,ij->i', out[1], out[1]) < 0.8).any():
            out[1] = np.add.reduceat(_aligned(q), starts, axis=0) / per_bin
        if not full.all():  # dropouts: interpolate the empty bins
            grid, filled = np.arange(k), np.flatnonzero(full)
            out = [
                np.column_stack([np.interp(grid, filled, x[:, j]) for j in range(x.shape[1])])
                for x in out
            ]
    out[1] = _aligned(out[1])
    norm = np.sqrt(np.einsum('ij,ij->i', out[1], out[1]))
    # Rows already of unit length to rounding stay as they are: dividing by 1 +- 1 ulp
    # would move them by an ulp, and resampling must be idempotent to the bit.
    norm[np.abs(norm - 1.0) < 1e-15] = 1.0
    out[1] = out[1] / norm[:, None]
    if not with_gripper:
        return tuple(out)
    if starts is None:
        status = np.asarray(window.grasp_status)
    else:
        grid_t = t[0] + np.arange(k) * dt
        nearest = np.clip(np.searchsorted(t, grid_t), 0, n - 1)
        left = np.clip(nearest - 1, 0, n - 1)
        nearest = np.where(np.abs(t[left] - grid_t) <= np.abs(t[nearest] - grid_t), left, nearest)
        status = np.asarray(window.grasp_status)[nearest]
    return (*out[:4], out[4][:, 0], status.astype(np.int8))


def _aligned(q: np.ndarray) -> np.ndarray:
    """Quaternions made sign-continuous (q and -q are one orientation): each row is flipped
    whenever it jumps to the antipode of the previous one."""
    neg = np.einsum('ij,ij->i', q[1:], q[:-1]) < 0
    if not neg.any():
        return q
    flips = np.cumprod(np.where(neg, -1.0, 1.0))
    return q * np.concatenate(([1.0], flips))[:, None]


def resample(samples: Samples, rate_hz: float) -> Samples:
    """The samples on the uniform grid of `resample_arrays` (the one resampler) at
    `rate_hz`, all columns, with grid times t0 + k / rate_hz. Used wherever data of one
    rate must look like data of another (KROCO files are 50 Hz; the live driver runs up
    to 1 kHz). A recording too short for two grid points (fewer than 2 samples, or
    shorter than half a period) becomes its first sample alone.
    """
    n = len(samples)
    if n == 0:
        return samples
    t = np.asarray(samples.t, dtype=np.float64)
    period = 1.0 / rate_hz
    if n < 2 or not t[-1] - t[0] >= period / 2:
        return samples.slice(0, 1)
    p, o, f, m, g, h = resample_arrays(samples, rate_hz, with_gripper=True)
    return Samples(t[0] + np.arange(len(p)) * period, p, o, f, m, g, h)
