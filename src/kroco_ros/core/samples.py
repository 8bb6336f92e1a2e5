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
    'x', 'y', 'z', 'qx', 'qy', 'qz', 'qw',
    'fx', 'fy', 'fz', 'mx', 'my', 'mz', 'gripper_width', 'grasp_status',
)
KROCO_RATE_HZ = 50.0


@dataclass(frozen=True)
class Samples:
    """N consecutive samples. `t` is in seconds (absolute or relative, as the caller keeps it)."""

    t: np.ndarray              # (N,)
    position: np.ndarray       # (N, 3) [m]
    orientation: np.ndarray    # (N, 4) x y z w
    force: np.ndarray          # (N, 3) [N]
    torque: np.ndarray         # (N, 3) [Nm]
    gripper_width: np.ndarray  # (N,)
    grasp_status: np.ndarray   # (N,) int8

    def __post_init__(self) -> None:
        n = len(self.t)
        shapes = {
            'position': (n, 3), 'orientation': (n, 4), 'force': (n, 3), 'torque': (n, 3),
            'gripper_width': (n,), 'grasp_status': (n,),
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

    def slice(self, start: int, stop: int) -> 'Samples':
        """Samples [start, stop)."""
        return Samples(*(getattr(self, f)[start:stop] for f in _FIELDS))

    def shifted(self, dt: float) -> 'Samples':
        """The same samples with `dt` added to every time."""
        return Samples(self.t + dt, *(getattr(self, f) for f in _FIELDS[1:]))

    @classmethod
    def from_kroco(cls, rows: np.ndarray, rate_hz: float = KROCO_RATE_HZ,
                   t0: float = 0.0) -> 'Samples':
        """Samples from a KROCO N x 15 array sampled at `rate_hz`."""
        rows = np.asarray(rows, dtype=np.float64)
        if rows.ndim != 2 or rows.shape[1] != 15:
            raise ValueError(f'a KROCO array is N x 15, got shape {rows.shape}')
        t = t0 + np.arange(len(rows)) / rate_hz
        return cls(t, rows[:, 0:3], rows[:, 3:7], rows[:, 7:10], rows[:, 10:13],
                   rows[:, 13].copy(), np.rint(rows[:, 14]).astype(np.int8))

    def to_kroco(self) -> np.ndarray:
        """The KROCO N x 15 array (times dropped)."""
        return np.column_stack([
            self.position, self.orientation, self.force, self.torque,
            self.gripper_width, self.grasp_status.astype(np.float64),
        ]).astype(np.float64)

    @classmethod
    def concatenate(cls, parts: list['Samples']) -> 'Samples':
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in _FIELDS))

    def finite_mask(self) -> np.ndarray:
        """True for samples whose every value is finite."""
        ok = np.isfinite(self.t)
        for f in ('position', 'orientation', 'force', 'torque'):
            ok &= np.isfinite(getattr(self, f)).all(axis=1)
        return ok & np.isfinite(self.gripper_width)


_FIELDS = ('t', 'position', 'orientation', 'force', 'torque', 'gripper_width', 'grasp_status')
