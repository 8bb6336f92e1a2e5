"""The low-pass filter of the wrench, streaming and offline alike.

A Butterworth low-pass as second-order sections (scipy), run in direct form II
transposed like `scipy.signal.sosfilt`; `LowPassFilter.filter` (offline, arrays) and
`LowPassFilter.step` (streaming) give the same values. It is designed for one nominal
sample rate: jitter of a few percent shifts the cutoff by as much, which is harmless; a
gap of more than `reset_gap` sample periods restarts it at the new sample (steady state,
no transient), so dropouts and pauses do not ring. A rate far from the nominal one is
reported once by `warnings()`.
"""

from __future__ import annotations

import numpy as np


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
