"""A queue bounded in items and in bytes that counts what it turns away.

Between a subscription callback, which must return at once so the middleware's own
queue never overflows unseen, and the thread that does the work (the classifier's
labelling). A burst that a replay or a recovering segmenter produces waits here; past
either bound the newest item is refused, counted, and the first refusal of a run of
them is announced, so nothing is lost without a count (issue 20, item 2).
"""

from __future__ import annotations

import collections
import threading
from typing import Generic, TypeVar

T = TypeVar('T')


class Inbox(Generic[T]):
    """FIFO of (item, size in bytes); thread-safe."""

    def __init__(self, max_items: int, max_bytes: int):
        if not (max_items >= 1 and max_bytes >= 1):
            raise ValueError('an inbox holds at least one item and one byte')
        self.max_items, self.max_bytes = int(max_items), int(max_bytes)
        self._items: collections.deque[tuple[T, int]] = collections.deque()
        self._bytes = 0
        self._cond = threading.Condition()
        self._closed = False
        self.dropped = 0  # refused because full, over the inbox's life
        self.dropped_bytes = 0
        self.peak_items = 0
        self.peak_bytes = 0
        self._refusing = False  # inside a run of refusals

    def put(self, item: T, nbytes: int) -> tuple[bool, bool]:
        """Queue `item`; (queued, first refusal of a run). An item larger than the whole
        byte bound is queued only into an empty inbox (it could never fit otherwise)."""
        with self._cond:
            fits = len(self._items) < self.max_items and (
                self._bytes + nbytes <= self.max_bytes or not self._items
            )
            if self._closed or not fits:
                self.dropped += 1
                self.dropped_bytes += nbytes
                first = not self._refusing
                self._refusing = True
                return False, first
            self._refusing = False
            self._items.append((item, nbytes))
            self._bytes += nbytes
            self.peak_items = max(self.peak_items, len(self._items))
            self.peak_bytes = max(self.peak_bytes, self._bytes)
            self._cond.notify()
            return True, False

    def get(self, timeout: float | None = None) -> T | None:
        """The oldest item, waiting up to `timeout` s; None when closed (and empty) or
        on timeout."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._items or self._closed, timeout):
                return None
            if not self._items:
                return None
            item, nbytes = self._items.popleft()
            self._bytes -= nbytes
            self._cond.notify_all()
            return item

    def join(self, timeout: float | None = None) -> bool:
        """Wait until the inbox is empty; True if it is."""
        with self._cond:
            return self._cond.wait_for(lambda: not self._items, timeout)

    def close(self) -> None:
        """Refuse from now on; `get` drains what is queued, then returns None."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def __len__(self) -> int:
        with self._cond:
            return len(self._items)
