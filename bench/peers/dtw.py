"""1-nearest-neighbour with multivariate dynamic time warping (DTW-D).

The classic time-series baseline: a window gets the label of the training window it can
be warped onto at the least cost. Channels as the other peer (standardised per channel),
downsampled to 10 Hz (bin means of 5 grid samples) to keep the quadratic cost bounded;
the cost of a path is divided by the summed lengths so long and short windows compare.
The dynamic programme runs along anti-diagonals, vectorised over all training windows.
"""

from __future__ import annotations

import numpy as np

from .channels import ChannelScaler, window_channels

DOWNSAMPLE = 5  # 50 Hz grid -> 10 Hz


def _down(s: np.ndarray) -> np.ndarray:
    n = max(1, len(s) // DOWNSAMPLE)
    return (
        s[: n * DOWNSAMPLE].reshape(n, -1, s.shape[1]).mean(axis=1)
        if len(s) >= DOWNSAMPLE
        else s.mean(axis=0, keepdims=True)
    )


def dtw_to_all(a: np.ndarray, B: np.ndarray, lens: np.ndarray) -> np.ndarray:
    """Normalised DTW distance of series a (La, C) to each of B (N, Lmax, C) of lengths lens."""
    la, lmax = len(a), B.shape[1]
    cost = np.sqrt(((a[None, :, None, :] - B[:, None, :, :]) ** 2).sum(axis=-1))  # (N, La, Lmax)
    D = np.full((len(B), la + 1, lmax + 1), np.inf)
    D[:, 0, 0] = 0.0
    for s in range(2, la + lmax + 1):
        i = np.arange(max(1, s - lmax), min(la, s - 1) + 1)
        j = s - i
        prev = np.minimum(np.minimum(D[:, i - 1, j - 1], D[:, i - 1, j]), D[:, i, j - 1])
        D[:, i, j] = cost[:, i - 1, j - 1] + prev
    return D[np.arange(len(B)), la, lens] / (la + lens)


class DtwNearestNeighbour:
    def fit(self, windows, y) -> DtwNearestNeighbour:
        series = [window_channels(w) for w in windows]
        self.scaler_ = ChannelScaler().fit(series)
        ds = [_down(self.scaler_.transform(s)) for s in series]
        self.lens_ = np.array([len(s) for s in ds])
        self.B_ = np.zeros((len(ds), self.lens_.max(), ds[0].shape[1]))
        for k, s in enumerate(ds):
            self.B_[k, : len(s)] = s
        self.y_ = np.asarray(y)
        return self

    def predict(self, windows) -> np.ndarray:
        out = []
        for w in windows:
            a = _down(self.scaler_.transform(window_channels(w)))
            out.append(self.y_[int(np.argmin(dtw_to_all(a, self.B_, self.lens_)))])
        return np.array(out)
