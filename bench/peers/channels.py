"""Multichannel series of a contact window for the peer classifiers.

The window is bin-averaged onto the 50 Hz grid (the same `resample_grid` the Table I
features use), then turned into channels that do not depend on the base frame:
|v|, |w|, |f|, |m|, power f.v, rotational power m.w, f along the motion. A general
classifier fed raw x/y/z columns would have to learn the frame's rotation from data.
"""

from __future__ import annotations

import numpy as np

from kroco_ros.core.recognition.features import RESAMPLE_HZ, _angular_velocity, resample_grid
from kroco_ros.core.samples import Samples

N_CHANNELS = 7


def window_channels(w: Samples, rate_hz: float = RESAMPLE_HZ) -> np.ndarray:
    """(L, 7) channels on the grid (velocities at midpoints, so L = K - 1 >= 1)."""
    p, q, f, m = resample_grid(w, rate_hz)
    dt = 1.0 / rate_hz
    v = np.diff(p, axis=0) / dt
    om = _angular_velocity(q, dt)
    fm, mm = 0.5 * (f[1:] + f[:-1]), 0.5 * (m[1:] + m[:-1])
    vn = np.linalg.norm(v, axis=1)
    power = np.einsum('ij,ij->i', fm, v)
    along = power / np.maximum(vn, 1e-3)
    return np.column_stack(
        (
            vn,
            np.linalg.norm(om, axis=1),
            np.linalg.norm(fm, axis=1),
            np.linalg.norm(mm, axis=1),
            power,
            np.einsum('ij,ij->i', mm, om),
            along,
        )
    )


class ChannelScaler:
    """Per-channel standardisation with training-set statistics (keeps magnitudes comparable
    across windows, unlike per-series z-normalisation, which would erase force levels)."""

    def fit(self, series: list[np.ndarray]) -> ChannelScaler:
        allv = np.vstack(series)
        self.mean_ = allv.mean(axis=0)
        self.std_ = allv.std(axis=0) + 1e-9
        return self

    def transform(self, s: np.ndarray) -> np.ndarray:
        return (s - self.mean_) / self.std_
