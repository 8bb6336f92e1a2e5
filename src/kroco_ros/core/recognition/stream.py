"""From three sensor topics to contact windows: joining them with real timing, checking
them, and segmenting them online. The segmenter node and the offline labeller both use
this, so a live run, a replayed bag and `kroco label` cut the same windows.

Each message is checked here, then judged by the clock rule (`clock.py`: which clock its
stamp is on), and joined with the other topics' into complete samples (`join.py`: the
wrench drives the sample clock, the pose is interpolated to each wrench stamp, the
gripper held, with no time-out); each sample's wrench is put in the base frame about the
moment point (`frames.py`) and segmented (`segmentation.OnlineSegmenter`).

Bad input is dropped with a warning, never passed on: non-finite values, values beyond
the limits below, wrench stamps that go backwards or repeat, samples with no pose within
the tolerance (a pose stream that stopped and resumed) and, should the pose stop
altogether, the oldest of more than `max_pending` waiting samples, so memory stays
bounded. Labelling resumes by itself when good input returns. Warnings come with a key
(one per kind of problem) for a caller's rate limiter.

Values (docs/robustness.md): a wrench with a force beyond `max_force_n` or a moment
beyond `max_torque_nm`, and a pose that moves faster than `max_speed_m_s` from the
previous pose (over at least 100 ms: stamps jitter, a simulator resets), are no
measurement of a hand-guided tool and are refused with a warning.

Signal conditioning (filtering, payload compensation, bias) plugs in as `conditioner`:
any callable `conditioner(t_ns, force, torque, orientation_xyzw) -> (force, torque)`
(numpy arrays of 3, 3 and 4 floats), applied to every joined sample once its wrench is in
the base frame at the TCP, before segmentation. None leaves the wrench as it is.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..samples import GRASP_UNKNOWN, Samples
from .clock import StreamClock
from .frames import WrenchFrame
from .join import JoinParams, Problems, TopicJoin
from .segmentation import OnlineSegmenter, SegmentationParams

#: conditioner(t_ns, force(3), torque(3), orientation_xyzw(4)) -> (force, torque)
Conditioner = Callable[[int, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]

_SPEED_MIN_DT_S = 0.1  # the pose speed is measured over at least this long


class StreamSegmenter:
    """Join wrench, pose and gripper with real timing and segment the samples online."""

    def __init__(
        self,
        params: SegmentationParams = SegmentationParams(),
        max_pending: int | None = None,
        epoch_ns: int | None = 0,
        conditioner: Conditioner | None = None,
        join: JoinParams = JoinParams(),
        arrival_clock: Callable[[], int] | None = None,
    ):
        # `arrival_clock` (live: time.monotonic_ns) times the messages' arrival, for the
        # clock rule (`StreamClock`); None (offline) judges stamps alone.
        # Window times are seconds since `epoch_ns`. The default 0 gives absolute times,
        # which float64 holds to about 0.2 us today; None takes the first stamp seen,
        # which keeps them exact to the nanosecond (what the segmenter node publishes).
        self.epoch_ns = epoch_ns
        self.segmenter = OnlineSegmenter(params)
        self.conditioner = conditioner
        self.join = join
        self.max_pending = join.max_pending if max_pending is None else max_pending
        self.problems = Problems()
        self.clock = StreamClock(join, self.max_pending, self.problems, arrival_clock)
        self.topics = TopicJoin(join, self.max_pending, self.problems, self._segment)
        frame = WrenchFrame(join)
        self._to_base = frame.to_base if frame.needed else None
        self._jump_ns = round(join.clock_jump_s * 1e9)
        self._frames: dict[str, str] = {}  # the frame_id each topic has shown
        self._prev_pose: tuple | None = None  # (stamp, position) of the last pose received
        self._truncated = 0  # the segmenter's count of windows cut at the maximum, seen
        self.samples = 0  # samples segmented
        # The open window's updates (start, first sample, samples) since take_updates.
        self.open_updates: list[tuple[float, int, Samples]] = []

    @property
    def dropped(self) -> int:
        """Messages or samples dropped as bad."""
        return self.problems.dropped

    @property
    def clock_changes(self) -> int:
        """Times the stream moved to a new clock."""
        return self.clock.changes

    # One method per topic; each returns the windows the new message closed.
    def add_wrench(
        self, stamp_ns: int, force, torque, frame_id: str | None = None
    ) -> list[Samples]:
        stamp_ns = int(stamp_ns)
        force, torque = tuple(force), tuple(torque)
        if not _finite(force + torque):
            return self.problems.drop(
                'nan', f'wrench at {stamp_ns * 1e-9:.6f} s has NaN or infinite values'
            )
        j = self.join
        if _norm(force) > j.max_force_n or _norm(torque) > j.max_torque_nm:
            return self.problems.drop(
                'limit',
                f'wrench at {stamp_ns * 1e-9:.6f} s beyond the plausible |f| {j.max_force_n:g} N '
                f'or |m| {j.max_torque_nm:g} Nm (parameters max_force_n, max_torque_nm)',
            )
        if frame_id is not None:
            self._check_frame('wrench', frame_id)
        if not self.clock.current(stamp_ns):
            if self.clock.candidate(stamp_ns, force, torque):
                return self._new_clock()
            return []
        if self.epoch_ns is None:
            self.epoch_ns = stamp_ns
        return self.topics.add_wrench(stamp_ns, force, torque)

    def add_pose(
        self, stamp_ns: int, position, orientation, frame_id: str | None = None
    ) -> list[Samples]:
        stamp_ns, position, orientation = int(stamp_ns), tuple(position), tuple(orientation)
        if not _finite(position + orientation):
            return self.problems.drop(
                'nan', f'pose at {stamp_ns * 1e-9:.6f} s has NaN or infinite values'
            )
        n2 = sum(x * x for x in orientation)
        if not 0.5 < n2 < 1.5:
            return self.problems.drop(
                'nan', f'pose at {stamp_ns * 1e-9:.6f} s is no unit quaternion'
            )
        prev, self._prev_pose = self._prev_pose, (stamp_ns, position)
        if prev is not None and 0 < abs(stamp_ns - prev[0]) <= self._jump_ns:
            # Over at least 100 ms: pose stamps jitter, a simulated arm is reset between demos.
            dt = max(abs(stamp_ns - prev[0]) * 1e-9, _SPEED_MIN_DT_S)
            speed = math.dist(position, prev[1]) / dt
            if speed > self.join.max_speed_m_s:
                return self.problems.drop(
                    'limit',
                    f'pose at {stamp_ns * 1e-9:.6f} s moved at {speed:.3g} m/s from the one '
                    f'before, beyond the plausible {self.join.max_speed_m_s:g} m/s (parameter '
                    'max_speed_m_s)',
                )
        if frame_id is not None:
            self._check_frame('pose', frame_id)
        if self.clock.far(self.topics.pose_t, stamp_ns):
            self.clock.hold('pose', stamp_ns, (position, orientation))
            return []
        return self.topics.add_pose(stamp_ns, position, orientation)

    def add_gripper(self, stamp_ns: int, width: float, grasp_status: int) -> list[Samples]:
        stamp_ns = int(stamp_ns)
        width, status = float(width), int(grasp_status)
        if math.isinf(width) or (math.isnan(width) and status != GRASP_UNKNOWN):
            return self.problems.drop(
                'nan', f'gripper at {stamp_ns * 1e-9:.6f} s has a NaN width with a known grasp'
            )
        if self.clock.far(self.topics.grip_t, stamp_ns):
            self.clock.hold('gripper', stamp_ns, (width, status))
            return []
        return self.topics.add_gripper(stamp_ns, width, status)

    def flush(self) -> list[Samples]:
        """End of stream: segment what can be, give up the rest, close the open window."""
        self.clock.refuse_candidates()  # too few to tell a new clock from a fault
        return self._close()

    def segment(self, samples: Samples, force=None, torque=None) -> list[Samples]:
        """`samples` as one whole stream stamped by their times `t` (seconds), each sample's
        pose, gripper and wrench in the order a driver publishes them, then `flush`: every
        window they give. `force` and `torque` (N x 3), if given, stand in for the samples'
        own wrench (what a sensor model, a load or noise makes of it)."""
        force = samples.force if force is None else force
        torque = samples.torque if torque is None else torque
        out = []
        for k in range(len(samples)):
            ns = int(round(samples.t[k] * 1e9))
            out += self.add_pose(ns, samples.position[k], samples.orientation[k])
            out += self.add_gripper(ns, samples.gripper_width[k], samples.grasp_status[k])
            out += self.add_wrench(ns, force[k], torque[k])
        return out + self.flush()

    def warnings(self) -> list[str]:
        """Problems found since the last call."""
        return [text for _, text in self.keyed_warnings()]

    def take_updates(self) -> list[tuple[float, int, Samples]]:
        """The open window's updates since the last call (OnlineSegmenter.open_update):
        (the window's start [s], index of the first sample, the samples), in order."""
        out, self.open_updates = self.open_updates, []
        return out

    def keyed_warnings(self) -> list[tuple[str, str]]:
        """Problems found since the last call, as (kind, text): kinds for rate limiting."""
        out, self.problems.warnings = self.problems.warnings, []
        return out

    def _close(self) -> list[Samples]:
        out = self.topics.flush()
        w = self.segmenter.flush()
        return out + ([w] if w is not None else [])

    def _new_clock(self) -> list[Samples]:
        """A new clock is confirmed: close the open window, start afresh on it."""
        out = self._close()
        samples, poses, grippers = self.clock.change()
        self.topics.restart(poses, grippers)
        for stamp, force, torque in samples:
            out += self.topics.add_wrench(stamp, force, torque)
        return out

    def _check_frame(self, topic: str, frame_id: str) -> None:
        seen = self._frames.setdefault(topic, frame_id)
        if seen != frame_id:
            self._frames[topic] = frame_id
            self.problems.warn(
                'frame',
                f'{topic} frame_id changed from {seen!r} to {frame_id!r} mid-stream; the '
                f'wrench is still taken as in the {self.join.wrench_frame} frame (parameter '
                'wrench_frame)',
            )

    def _segment(self, stamp, force, torque, position, orientation, width, status):
        """The join's sink: one complete sample in the base frame, conditioned, segmented."""
        if self._to_base is not None:
            force, torque = self._to_base(force, torque, orientation)
        if self.conditioner is not None:
            force, torque = self.conditioner(
                stamp, np.array(force), np.array(torque), np.array(orientation)
            )
        self.samples += 1
        window = self.segmenter.push(
            (stamp - self.epoch_ns) * 1e-9, position, orientation, force, torque, width, status
        )
        update = self.segmenter.open_update()
        if update is not None:
            self.open_updates.append(update)
        if self.segmenter.truncated != self._truncated:
            self._truncated = self.segmenter.truncated
            s = self.segmenter
            self.problems.warn(
                'max_window',
                f'a contact held longer than {s.max_window_s:g} s or {s.max_window_samples} '
                f'samples: window closed at {stamp * 1e-9:.6f} s and a new one started '
                '(parameters max_window_s, max_window_samples)',
            )
        return window


def _norm(v: tuple) -> float:
    return math.hypot(v[0], v[1], v[2])  # no overflow on the way for 1e300


def _finite(values: tuple) -> bool:
    return all(map(math.isfinite, values))  # map, not a generator: half the cost per sample
