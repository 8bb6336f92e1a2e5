"""From three sensor topics to contact windows: joining samples by stamp, checking them,
and segmenting them online. The segmenter node and the offline labeller both use this,
so a live run, a replayed bag and `kroco label` cut the same windows.

The driver publishes wrench, pose and gripper with the same header stamp for sample k
(CONTRACT.md). A sample is complete once all three parts with one stamp have arrived, in
any order across topics. Each topic itself arrives in order, as a reliable DDS topic
does, so a sample still missing a part is given up exactly when every topic it lacks
has already delivered a newer stamp: that part was lost. No time-out is involved, so
the result does not depend on how far apart the topics run (a bag replayed at 20x
bunches them much more than a live graph does). Bad input is dropped with a warning,
never passed on: non-finite values, stamps that go backwards or repeat, samples one of
whose parts was lost, and, should a topic stop altogether, the oldest of more than
`max_pending` waiting samples.

Signal conditioning (filtering, payload compensation, bias) plugs in as `conditioner`:
any callable `conditioner(t_ns, force, torque, orientation_xyzw) -> (force, torque)`
(numpy arrays of 3, 3 and 4 floats), applied to every joined sample once its wrench is in
the base frame at the TCP, before segmentation. None leaves the wrench as it is.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable

import numpy as np

from .samples import Samples
from .segmentation import OnlineSegmenter, SegmentationParams

_PARTS = ('wrench', 'pose', 'gripper')

#: conditioner(t_ns, force(3), torque(3), orientation_xyzw(4)) -> (force, torque)
Conditioner = Callable[[int, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


class StreamSegmenter:
    """Join wrench/pose/gripper parts by stamp and segment the complete samples online."""

    def __init__(
        self,
        params: SegmentationParams = SegmentationParams(),
        max_pending: int = 5000,
        epoch_ns: int | None = 0,
        conditioner: Conditioner | None = None,
    ):
        # Window times are seconds since `epoch_ns`. The default 0 gives absolute times,
        # which float64 holds to about 0.2 us today; None takes the first stamp seen,
        # which keeps them exact to the nanosecond (what the segmenter node publishes).
        self.epoch_ns = epoch_ns
        self.segmenter = OnlineSegmenter(params)
        self.conditioner = conditioner
        self.max_pending = max_pending
        self._newest = {p: -1 for p in _PARTS}  # newest stamp each topic has delivered
        self._pending: dict[int, dict[str, tuple]] = {}
        self._order: list[int] = []  # heap of the pending stamps
        self._last_ns: int | None = None  # stamp of the newest complete sample
        self._warnings: list[str] = []
        self._ending = False
        self.samples = 0  # complete samples segmented
        self.dropped = 0  # parts or samples dropped as bad

    # One method per topic; each returns the windows the new sample closed.
    def add_wrench(self, stamp_ns: int, force, torque) -> list[Samples]:
        return self._add('wrench', stamp_ns, (tuple(force), tuple(torque)))

    def add_pose(self, stamp_ns: int, position, orientation) -> list[Samples]:
        return self._add('pose', stamp_ns, (tuple(position), tuple(orientation)))

    def add_gripper(self, stamp_ns: int, width: float, grasp_status: int) -> list[Samples]:
        return self._add('gripper', stamp_ns, (float(width), int(grasp_status)))

    def flush(self) -> list[Samples]:
        """End of stream: segment what is complete, give up the rest, close the open window."""
        self._ending = True
        out = self._emit_ready()
        self._ending = False
        w = self.segmenter.flush()
        return out + ([w] if w is not None else [])

    def warnings(self) -> list[str]:
        """Problems found since the last call."""
        out, self._warnings = self._warnings, []
        return out

    def _warn(self, text: str) -> None:
        self.dropped += 1
        self._warnings.append(text)

    def _add(self, part: str, stamp_ns: int, values: tuple) -> list[Samples]:
        stamp_ns = int(stamp_ns)
        if not _finite(values):
            self._warn(
                f'{part} sample at {stamp_ns * 1e-9:.6f} s has NaN or infinite values; dropped'
            )
            return []
        if self._last_ns is not None and stamp_ns <= self._last_ns:
            what = 'repeats' if stamp_ns == self._last_ns else 'is older than'
            self._warn(
                f'{part} stamp {stamp_ns * 1e-9:.6f} s {what} the last complete sample '
                f'({self._last_ns * 1e-9:.6f} s); dropped'
            )
            return []
        entry = self._pending.get(stamp_ns)
        if entry is None:
            entry = self._pending[stamp_ns] = {}
            heapq.heappush(self._order, stamp_ns)
        if part in entry:
            self._warn(f'second {part} message with stamp {stamp_ns * 1e-9:.6f} s; dropped')
            return []
        entry[part] = values
        if self.epoch_ns is None:
            self.epoch_ns = stamp_ns
        if stamp_ns > self._newest[part]:
            self._newest[part] = stamp_ns
        return self._emit_ready()

    def _emit_ready(self) -> list[Samples]:
        """Segment complete samples in stamp order. An incomplete sample holds back the
        newer ones until each topic it lacks has moved past it; then it is given up."""
        out = []
        while self._order:
            oldest = self._order[0]
            entry = self._pending[oldest]
            if len(entry) < len(_PARTS):
                lost = all(self._newest[p] > oldest for p in _PARTS if p not in entry)
                if lost or self._ending or len(self._pending) > self.max_pending:
                    missing = [p for p in _PARTS if p not in entry]
                    heapq.heappop(self._order)
                    del self._pending[oldest]
                    self._warn(
                        f'sample at {oldest * 1e-9:.6f} s never got its '
                        f'{", ".join(missing)}; dropped'
                    )
                    continue
                break
            heapq.heappop(self._order)
            del self._pending[oldest]
            self._last_ns = oldest
            self.samples += 1
            (force, torque), (position, orientation), (width, status) = (
                entry['wrench'],
                entry['pose'],
                entry['gripper'],
            )
            if self.conditioner is not None:
                force, torque = self.conditioner(
                    oldest, np.array(force), np.array(torque), np.array(orientation)
                )
            w = self.segmenter.push(
                (oldest - self.epoch_ns) * 1e-9, position, orientation, force, torque, width, status
            )
            if w is not None:
                out.append(w)
        return out


def _finite(values) -> bool:
    for v in values:
        if isinstance(v, tuple):
            if not all(math.isfinite(x) for x in v):
                return False
        elif not math.isfinite(v):
            return False
    return True
