"""How long something took, over a run, for a node's final report: count, median, p99, max."""

from __future__ import annotations

from collections import deque


class Latency:
    """Durations [s] of `what` (the last 10,000 kept for the percentiles)."""

    KEEP = 10_000

    def __init__(self, what: str):
        self.what = what
        self.n = 0
        self.max = 0.0
        self._last: deque[float] = deque(maxlen=self.KEEP)

    def add(self, s: float) -> None:
        self.n += 1
        self.max = max(self.max, s)
        self._last.append(s)

    def summary(self) -> str:
        if not self.n:
            return f'{self.what}: none'
        v = sorted(self._last)
        med, p99 = v[len(v) // 2], v[min(len(v) - 1, int(0.99 * len(v)))]
        return (
            f'{self.what}: {med * 1e3:.1f} ms median, {p99 * 1e3:.1f} ms p99, '
            f'{self.max * 1e3:.1f} ms max ({self.n})'
        )
