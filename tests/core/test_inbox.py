"""core.inbox: bounded in items and in bytes, FIFO, and every refusal counted."""

from __future__ import annotations

import threading

from kroco_ros.core.inbox import Inbox


def test_bounds_in_items_and_bytes_and_counts_each_refusal():
    box: Inbox[int] = Inbox(max_items=3, max_bytes=100)
    assert box.put(1, 40) == (True, False) and box.put(2, 40) == (True, False)
    assert box.put(3, 40) == (False, True)  # over the bytes: the first refusal of a run
    assert box.put(4, 10) == (True, False)  # fits again: the run ended
    assert box.put(5, 1) == (False, True)  # over the items
    assert box.put(6, 1) == (False, False)  # the same run: not announced again
    assert (box.dropped, box.dropped_bytes) == (3, 42)
    assert [box.get(0), box.get(0), box.get(0), box.get(0)] == [1, 2, 4, None]
    assert box.put(7, 1000) == (True, False)  # larger than the bound, into an empty inbox
    assert box.peak_items == 3 and box.peak_bytes == 1000


def test_close_drains_what_is_queued_then_ends_the_reader():
    box: Inbox[int] = Inbox(10, 10_000)
    got: list[int] = []
    reader = threading.Thread(target=lambda: got.extend(iter(box.get, None)))
    reader.start()
    for i in range(5):
        box.put(i, 1)
    box.close()
    reader.join(5)
    assert got == [0, 1, 2, 3, 4] and not reader.is_alive()
    assert box.put(9, 1) == (False, True) and box.dropped == 1  # closed: refused, counted
