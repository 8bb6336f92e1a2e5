"""The teaching console's force panel: |F| of the contact beside the labels.

The trace comes from `contact_windows`, not from the 1 kHz `wrench`: while a contact goes
on, the segmenter's open updates extend it (the contact's force as it happens, a few times
a second), and the closed window replaces it whole. So the console adds no reader to the
sensor topics and never slows the graph. `ForceTraces` keeps the last windows' |F| (no
Textual, no ROS); `ForcePanel` shows one of them as a sparkline with its peak.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
from textual.app import ComposeResult
from textual.containers import Vertical
from textual.widgets import Sparkline, Static

#: Windows whose trace is kept (the oldest forgotten first).
KEPT_WINDOWS = 50
#: At most this many points go to the sparkline (each the peak of its stretch).
SHOWN_POINTS = 240


@dataclass
class Trace:
    norm: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))  # |F| [N]
    duration_s: float = 0.0
    open: bool = True


class ForceTraces:
    """|F| per contact window, from its messages as they come (open updates appended at
    their first sample, a closed window replacing the trace whole). Thread-safe: the
    graph's thread adds, the screen's reads; `version` counts the changes."""

    def __init__(self, kept: int = KEPT_WINDOWS):
        self.kept = kept
        self.traces: OrderedDict[int, Trace] = OrderedDict()
        self.latest: int | None = None  # the window of the newest message
        self.version = 0
        self._lock = threading.Lock()

    def add(self, window_id: int, first: int, force, t_last: float, is_open: bool) -> None:
        """`force`: the message's 3N forces (x y z per sample); `first`: the index of its
        first sample in the whole window; `t_last`: its last sample's time since the
        window's start [s]."""
        f = np.asarray(force, dtype=np.float64).reshape(-1, 3)
        norm = np.linalg.norm(f, axis=1).astype(np.float32)
        with self._lock:
            old = self.traces.get(window_id)
            tr = Trace() if old is None or (first == 0 and not is_open) else old
            head = tr.norm[: max(0, min(first, len(tr.norm)))]  # a lost update: a gap
            norm = np.concatenate([head, norm]) if first > 0 else norm
            duration = max(tr.duration_s, float(t_last))
            self.traces[window_id] = Trace(norm, duration, is_open)  # never changed later
            self.traces.move_to_end(window_id)
            self.latest = window_id
            while len(self.traces) > self.kept:
                self.traces.popitem(last=False)
            self.version += 1

    def get(self, window_id: int | None) -> Trace | None:
        with self._lock:
            return None if window_id is None else self.traces.get(window_id)


class ForcePanel(Vertical):
    """One window's |F| as a sparkline, with its id, peak and duration above it."""

    DEFAULT_CSS = """
    ForcePanel { width: 30; height: 1fr; border-left: solid $primary; padding: 0 1; }
    ForcePanel #force-title { height: 2; }
    ForcePanel Sparkline { height: 1fr; }
    """

    def compose(self) -> ComposeResult:
        yield Static('|F| of the contact: none yet', id='force-title')
        yield Sparkline([], id='force-trace')

    def show(self, window_id: int | None, trace: Trace | None) -> None:
        titles, sparks = self.query('#force-title'), self.query('#force-trace')
        if not titles or not sparks:
            return  # not composed yet, or being taken down with the app
        title, spark = titles.first(Static), sparks.first(Sparkline)
        if trace is None or window_id is None or len(trace.norm) == 0:
            title.update('|F| of the contact: none yet')
            spark.data = []
            return
        live = ' [b]live[/]' if trace.open else ''
        title.update(
            f'window {window_id}{live}\n|F| peak {float(trace.norm.max()):.1f} N, '
            f'{trace.duration_s:.1f} s'
        )
        spark.data = peaks(trace.norm, SHOWN_POINTS)


def peaks(norm: np.ndarray, points: int) -> list[float]:
    """`norm` in at most `points` values, each the largest of its stretch."""
    if len(norm) <= points:
        return norm.tolist()
    edges = np.linspace(0, len(norm), points + 1).astype(int)[:-1]
    return np.maximum.reduceat(norm, edges).tolist()
