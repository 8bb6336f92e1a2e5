"""Rate-limited warnings: a flood of bad samples must not flood the log."""

from __future__ import annotations

import time


class WarningLimiter:
    """Logs at most one warning per `period_s` per kind, counting what it held back."""

    def __init__(self, logger, period_s: float = 2.0):
        self.logger = logger
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}
        self.total = 0

    def warn(self, kind: str, text: str) -> None:
        self.total += 1
        now = time.monotonic()
        if now - self._last.get(kind, -1e18) < self.period_s:
            self._held[kind] = self._held.get(kind, 0) + 1
            return
        held = self._held.pop(kind, 0)
        self._last[kind] = now
        self.logger.warning(text + (f' (and {held} more like it)' if held else ''))

    def decoded(self, decode, buf: bytes, what: str):
        """`decode(buf)`, or None, with a warning of this kind (`decode <what>`), for a
        message that does not decode: dropped, and the node goes on."""
        try:
            return decode(buf)
        except Exception as e:  # undecodable
            self.warn(f'decode {what}', f'{what} message dropped: {e}')
            return None
