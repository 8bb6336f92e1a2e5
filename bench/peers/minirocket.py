"""A MiniRocket-style classifier: random dilated convolutions + PPV pooling + ridge.

After Dempster, Schmidt and Webb (MiniRocket, 2021): the 84 length-9 kernels with weights
-1 (six) and 2 (three), several dilations, biases from quantiles of the convolution of a
training example, and the proportion of positive values (PPV) of each convolution as a
feature; a ridge classifier with cross-validated regularisation on top. Multichannel as
in MiniRocket's multivariate form: each kernel sums the convolutions of a random subset
of channels. Windows of any length: PPV is a proportion, so each window is convolved at
its own length (zero padding of 4 d at both ends).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from .channels import N_CHANNELS, ChannelScaler, window_channels

_COMBOS = np.array(list(combinations(range(9), 3)))  # (84, 3) positions of the 2s
DILATIONS = (1, 2, 4, 8, 16, 32)
N_BIASES = 4


def _convolutions(x: np.ndarray, d: int) -> np.ndarray:
    """All 84 kernels at dilation d on a (C, L) series: (84, C, L)."""
    _c, n = x.shape
    xp = np.pad(x, ((0, 0), (4 * d, 4 * d)))
    shifts = np.stack([xp[:, j * d : j * d + n] for j in range(9)])  # (9, C, L)
    # w . x = -sum(x) + 3 sum(x at the three 2-positions)
    return 3.0 * shifts[_COMBOS].sum(axis=1) - shifts.sum(axis=0)


class MiniRocketClassifier:
    def __init__(self, random_state: int = 0):
        self.random_state = random_state

    def _series(self, windows) -> list[np.ndarray]:
        return [window_channels(w) for w in windows]

    def fit(self, windows, y) -> MiniRocketClassifier:
        from sklearn.linear_model import RidgeClassifierCV
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        rng = np.random.default_rng(self.random_state)
        series = self._series(windows)
        self.scaler_ = ChannelScaler().fit(series)
        xs = [self.scaler_.transform(s).T for s in series]
        # Channel subset of each kernel (1..3 channels) and biases per dilation.
        self.masks_ = {}
        self.biases_ = {}
        for d in DILATIONS:
            mask = np.zeros((len(_COMBOS), N_CHANNELS))
            for k in range(len(_COMBOS)):
                mask[k, rng.choice(N_CHANNELS, rng.integers(1, 4), replace=False)] = 1.0
            self.masks_[d] = mask
            ex = xs[rng.integers(len(xs))]
            conv = np.einsum('kcl,kc->kl', _convolutions(ex, d), mask)
            qs = (
                np.arange(N_BIASES)[None, :] / N_BIASES
                + (np.arange(len(_COMBOS))[:, None] * 0.6180339887)
            ) % 1.0
            self.biases_[d] = np.stack([np.quantile(conv[k], qs[k]) for k in range(len(_COMBOS))])
        F = np.array([self._features(x) for x in xs])
        self.clf_ = make_pipeline(
            StandardScaler(), RidgeClassifierCV(alphas=np.logspace(-3, 3, 10))
        ).fit(F, y)
        return self

    def _features(self, x: np.ndarray) -> np.ndarray:
        out = []
        for d in DILATIONS:
            conv = np.einsum('kcl,kc->kl', _convolutions(x, d), self.masks_[d])  # (84, L)
            out.append((conv[:, None, :] > self.biases_[d][:, :, None]).mean(axis=2).ravel())
        return np.concatenate(out)

    def predict(self, windows) -> np.ndarray:
        F = np.array([self._features(self.scaler_.transform(s).T) for s in self._series(windows)])
        return self.clf_.predict(F)
