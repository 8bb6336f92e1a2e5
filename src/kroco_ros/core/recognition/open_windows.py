"""The open windows a classifier is shown while their contacts go on (issue 22): each
update (a ContactWindow with `open` true) brings the samples from `first_sample` on, and
the window so far is their concatenation. Bounded: at most MAX_OPEN windows (the oldest
is forgotten; a segmenter has one open at a time) and WINDOW_SAMPLES_CAP samples each.
An update that does not continue its window (a lost message: `first_sample` is not the
number of samples held) starts it again from that update only if it is the first
(`first_sample` 0); else the window is forgotten until it closes, and counted."""

from __future__ import annotations

import collections

import numpy as np

from ..samples import SAMPLE_FIELDS, Samples
from .segmentation import WINDOW_SAMPLES_CAP

#: Open windows held at once.
MAX_OPEN = 8


class OpenWindows:
    def __init__(self) -> None:
        self._held: collections.OrderedDict[int, list[Samples]] = collections.OrderedDict()
        self._n: dict[int, int] = {}
        self.gaps = 0  # updates that did not continue their window

    def update(self, window_id: int, first_sample: int, part: Samples) -> Samples | None:
        """The window so far with this update, or None when it cannot be continued."""
        if first_sample == 0:
            self._held[window_id], self._n[window_id] = [], 0
        elif self._n.get(window_id) != first_sample:
            self.gaps += 1
            self.close(window_id)
            return None
        self._held.move_to_end(window_id)
        if self._n[window_id] + len(part) > WINDOW_SAMPLES_CAP:
            self.close(window_id)
            return None
        self._held[window_id].append(part)
        self._n[window_id] += len(part)
        while len(self._held) > MAX_OPEN:
            old, _ = self._held.popitem(last=False)
            self._n.pop(old, None)
        parts = self._held[window_id]
        if len(parts) > 1:  # joined once, then kept as one
            parts[:] = [
                Samples(*(np.concatenate([getattr(p, f) for p in parts]) for f in SAMPLE_FIELDS))
            ]
        return parts[0]

    def close(self, window_id: int) -> None:
        """Forget a window (its closed form arrived, or it cannot be continued)."""
        self._held.pop(window_id, None)
        self._n.pop(window_id, None)

    def __len__(self) -> int:
        return len(self._held)

    def __contains__(self, window_id: int) -> bool:
        return window_id in self._held
