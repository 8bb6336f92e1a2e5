"""Contact-state segmentation (paper Sec. IV-B), offline on arrays and online per sample.

A sample is in contact when ||f|| > delta_f or ||m|| > delta_m; a contact segment starts
where either norm crosses its threshold upwards (the paper's criterion) and ends at the
last sample in contact. Free-motion gaps shorter than `gap_s` (250 ms in the paper)
between two segments are removed, merging them. The gap is measured between the last
sample in contact and the next one, so the result does not depend on the sample rate.
Segments shorter than `min_duration_s` or with fewer than `min_samples` samples are
noise, not contacts, and are dropped. A contact held longer than `max_window_s` or for
`max_window_samples` samples is no single skill demonstration and would hold memory
without bound: it is closed at the contact sample that reaches either limit, and the
contact that goes on starts a new window (the stream segmenter warns), never dropped.

Both forms give the same windows on the same stream: the online one closes a segment as
soon as `gap_s` has passed without contact, which is exactly when the offline rule can
no longer merge it with anything that follows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..parameters import Allowed, Integer, Number, ParameterError, check_fields
from ..samples import MAX_GRID_POINTS, Samples

#: The most samples any window may hold, in the segmenter's parameter and in a window a
#: classifier accepts from the topic (ten times the default: 10 min at 1.67 kHz; 112 MB
#: of samples): beyond it a sender, not a teacher, controls the size.
WINDOW_SAMPLES_CAP = 1_000_000
#: The longest window the classifier measures (its grid: MAX_GRID_POINTS at 50 Hz, 1 h).
MAX_WINDOW_S = MAX_GRID_POINTS / 50.0


@dataclass(frozen=True)
class SegmentationParams:
    force_threshold: float = 2.0  # delta_f [N]
    torque_threshold: float = 0.3  # delta_m [Nm]
    gap_s: float = 0.25  # free-motion gaps shorter than this are merged
    min_duration_s: float = 0.05  # shorter segments are dropped as noise
    min_samples: int = 3
    max_window_s: float = 60.0  # a longer contact is closed and a new window started
    max_window_samples: int = 100_000  # the same in samples (60 s at 1.67 kHz)
    # While a contact is open, its samples so far are given at most this often (sample
    # time; OnlineSegmenter.open_update), for provisional labels; 0: only closed windows.
    open_update_s: float = 0.25

    # What each may be (core/parameters.py): the thresholds up to the plausible wrench
    # (join.py MAX_FORCE_N, MAX_TORQUE_NM: a larger reading is refused, so a larger
    # threshold never triggers), a gap up to a minute, windows up to what the classifier
    # measures (MAX_WINDOW_S, 1 h) and holds (WINDOW_SAMPLES_CAP).
    ALLOWED: ClassVar[dict[str, Allowed]] = {
        'force_threshold': Number(above=0, hi=10_000),
        'torque_threshold': Number(above=0, hi=1_000),
        'gap_s': Number(lo=0, hi=60),
        'min_duration_s': Number(lo=0, hi=MAX_WINDOW_S),
        'min_samples': Integer(1, WINDOW_SAMPLES_CAP),
        'max_window_s': Number(above=0, hi=MAX_WINDOW_S),
        'max_window_samples': Integer(2, WINDOW_SAMPLES_CAP),
        'open_update_s': Number(lo=0, hi=60),
    }

    def __post_init__(self) -> None:
        check_fields(self)
        # A window is cut at the maximum: a minimum beyond it would drop every window.
        if not self.min_duration_s < self.max_window_s:
            raise ParameterError(
                'min_duration_s', self.min_duration_s, f'below max_window_s ({self.max_window_s:g})'
            )
        if not self.min_samples <= self.max_window_samples:
            raise ParameterError(
                'min_samples',
                self.min_samples,
                f'at most max_window_samples ({self.max_window_samples})',
            )


def in_contact(force: np.ndarray, torque: np.ndarray, params: SegmentationParams) -> np.ndarray:
    """Per-sample contact state: ||f|| > delta_f or ||m|| > delta_m."""
    return (np.linalg.norm(force, axis=-1) > params.force_threshold) | (
        np.linalg.norm(torque, axis=-1) > params.torque_threshold
    )


def segment_indices(
    t: np.ndarray,
    force: np.ndarray,
    torque: np.ndarray,
    params: SegmentationParams = SegmentationParams(),
) -> list[tuple[int, int]]:
    """Offline segmentation: [start, stop) sample index ranges of the contact segments."""
    contact = in_contact(np.asarray(force), np.asarray(torque), params)
    idx = np.flatnonzero(contact)
    if idx.size == 0:
        return []
    t = np.asarray(t, dtype=np.float64)
    # Split runs of contact samples wherever the time between two consecutive contact
    # samples (with free samples between them) reaches the gap.
    breaks = np.flatnonzero((np.diff(idx) > 1) & (np.diff(t[idx]) >= params.gap_s))
    starts = np.concatenate(([idx[0]], idx[breaks + 1]))
    lasts = np.concatenate((idx[breaks], [idx[-1]]))
    out = []
    for a, b in zip(starts.tolist(), lasts.tolist()):
        while t[b] - t[a] >= params.max_window_s or b + 1 - a >= params.max_window_samples:
            # Too long: cut at the first contact sample reaching a limit, as online.
            run = idx[np.searchsorted(idx, a) : np.searchsorted(idx, b) + 1]
            hit = (t[run] - t[a] >= params.max_window_s) | (
                run + 1 - a >= params.max_window_samples
            )
            cut = int(run[np.argmax(hit)])
            if _long_enough(t[a], t[cut], cut + 1 - a, params):
                out.append((a, cut + 1))
            if cut == b:
                break
            a = int(idx[np.searchsorted(idx, cut) + 1])
        else:
            if _long_enough(t[a], t[b], b + 1 - a, params):
                out.append((a, b + 1))
    return out


def segment(samples: Samples, params: SegmentationParams = SegmentationParams()) -> list[Samples]:
    """Offline segmentation of a stream into contact windows."""
    return [
        samples.slice(a, b)
        for a, b in segment_indices(samples.t, samples.force, samples.torque, params)
    ]


def _long_enough(t_first: float, t_last: float, n: int, params: SegmentationParams) -> bool:
    return n >= params.min_samples and (t_last - t_first) >= params.min_duration_s


# Column layout of the online buffer: t, p(3), o(4), f(3), m(3), g, h.
_NCOL = 16


class OnlineSegmenter:
    """The same segmentation, one sample at a time, for a live stream.

    `push` returns the contact window that the sample closed, or None. Samples must
    arrive with strictly increasing, finite times; the caller checks that (see
    `kroco_ros.core.recognition.join`), this class only segments.
    """

    def __init__(self, params: SegmentationParams = SegmentationParams()):
        self.params = params
        self.max_window_s = params.max_window_s
        self.max_window_samples = params.max_window_samples
        self._buf = np.empty((1024, _NCOL))
        self._n = 0  # samples buffered since the segment started
        self._last_contact = -1  # buffer index of the last sample in contact
        self._sent = 0  # samples of the open window given by open_update
        self._update_t = 0.0  # sample time of the last update (or of the window's start)
        self.truncated = 0  # windows cut at max_window_s or max_window_samples

    @property
    def in_segment(self) -> bool:
        return self._last_contact >= 0

    def push(
        self,
        t: float,
        position,
        orientation,
        force,
        torque,
        gripper_width: float,
        grasp_status: int,
    ) -> Samples | None:
        p = self.params
        contact = (_norm3(force) > p.force_threshold) or (_norm3(torque) > p.torque_threshold)
        closed = None
        if not self.in_segment:
            if not contact:
                return None
            self._n = 0
        elif t - self._buf[self._last_contact, 0] >= p.gap_s:
            if not contact:
                return self._close()
            if self._n - 1 > self._last_contact:
                # Free samples came between, but none of them was `gap_s` past the last
                # contact (low rate or dropouts): only this contact sample shows that the
                # gap was long enough. The offline rule splits here too; start anew.
                closed = self._close()
                self._n = 0
        self._append(t, position, orientation, force, torque, gripper_width, grasp_status)
        if contact:
            self._last_contact = self._n - 1
            if t - self._buf[0, 0] >= self.max_window_s or self._n >= self.max_window_samples:
                # A contact held for minutes is no skill demonstration; cut it so memory
                # stays bounded. The contact that goes on starts the next window.
                self.truncated += 1
                return self._close()
        return closed

    def open_update(self) -> tuple[float, int, Samples] | None:
        """(the window's start time, index of the first sample given, the samples) of the
        open window's samples in contact not given yet, once `open_update_s` of sample time
        has passed since the last update (or the window's start) and the window so far is
        long enough to be published when it closes; else None. The parts given, in order,
        are the closed window's first samples: it is published whole when it closes."""
        p = self.params
        n = self._last_contact + 1
        if not self.in_segment or p.open_update_s <= 0 or n <= self._sent:
            return None
        b = self._buf
        if b[self._n - 1, 0] - self._update_t < p.open_update_s:
            return None
        if not _long_enough(b[0, 0], b[n - 1, 0], n, p):
            return None
        first, self._sent, self._update_t = self._sent, n, b[self._n - 1, 0]
        return float(b[0, 0]), first, _samples(b[first:n].copy())

    def flush(self) -> Samples | None:
        """Close the open segment, if any (end of stream)."""
        return self._close() if self.in_segment else None

    def reset(self) -> None:
        self._n = 0
        self._last_contact = -1

    def _append(self, t, position, orientation, force, torque, width, status) -> None:
        if self._n == 0:  # a window starts
            self._sent, self._update_t = 0, t
        if self._n == len(self._buf):
            self._buf = np.concatenate([self._buf, np.empty_like(self._buf)])
        row = self._buf[self._n]
        row[0] = t
        row[1:4] = position
        row[4:8] = orientation
        row[8:11] = force
        row[11:14] = torque
        row[14] = width
        row[15] = status
        self._n += 1

    def _close(self) -> Samples | None:
        n = self._last_contact + 1
        b = self._buf[:n]
        self.reset()
        if not _long_enough(b[0, 0], b[n - 1, 0], n, self.params):
            return None
        return _samples(b.copy())


def _samples(b: np.ndarray) -> Samples:
    """Buffer rows (t, position, orientation, force, torque, width, status) as Samples."""
    return Samples(
        b[:, 0], b[:, 1:4], b[:, 4:8], b[:, 8:11], b[:, 11:14], b[:, 14], b[:, 15].astype(np.int8)
    )


def _norm3(v) -> float:
    x, y, z = v
    return (x * x + y * y + z * z) ** 0.5
