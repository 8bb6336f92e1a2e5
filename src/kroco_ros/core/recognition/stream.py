"""From three sensor topics to contact windows: joining them with real timing, checking
them, and segmenting them online. The segmenter node and the offline labeller both use
this, so a live run, a replayed bag and `kroco label` cut the same windows.

The wrench drives the sample clock: every wrench message becomes one sample, at its
stamp. Real arms publish the pose from another broadcaster, at another rate and with its
own stamps, so the pose is interpolated to each wrench stamp from the poses around it
(linear for the position, slerp for the orientation) when they lie within
`pose_tolerance_s` of it; a pose with the wrench's very stamp (our own driver) is taken
as it is. The gripper comes from a separate node at 10-50 Hz or not at all: its state is
held from the newest message stamped at or before the wrench (sample-and-hold) for at
most `gripper_max_age_s`, then, like a missing source, it is UNKNOWN (-2, width NaN).

A wrench sample waits only until a pose stamped at or after it has arrived. No time-out
is involved, so the result does not depend on how far apart the topics run (a bag
replayed at 20x bunches them much more than a live graph does): a pose that arrives late
still finds its samples waiting. Each topic is expected in stamp order, as a reliable DDS
topic delivers it; a message that comes out of order is put back in its place while that
still changes nothing already segmented (a wrench before the pose past it, any pose or
gripper message within the tolerance), and dropped otherwise.

Bad input is dropped with a warning, never passed on: non-finite values, wrench stamps
that go backwards or repeat, samples with no pose within the tolerance (a pose stream
that stopped and resumed) and, should the pose stop altogether, the oldest of more than
`max_pending` waiting samples, so memory stays bounded. Labelling resumes by itself when
good input returns. Warnings come with a key (one per kind of problem) for a caller's
rate limiter.

Time, in the sensor stamps (docs/robustness.md), measured against the reference: the
newest wrench stamp taken on the current clock. A wrench stamped within `clock_jump_s` of
it is on the same clock: newer is the normal case; older but after the last segmented
sample is out of order and put back in its place; older still is stale and dropped. A
wrench farther than `clock_jump_s` from the reference, either way, is a candidate for a
new clock and is held, not segmented: an isolated one (ten years ahead, or one late
message of a bag) is refused as soon as the next sample on the current clock comes. The
stream moves to the new clock only when `clock_confirm_samples` candidates, each within
`clock_jump_s` after the one before and spanning at least `clock_confirm_s`, arrive with
no sample on the current clock between them, and, live, once the current clock has not
been heard for `clock_quiet_s` by arrival (a restarted driver, a bag played again, a
`/clock` reset, a sensor that resumes after a pause): then the open window is closed,
the stream starts afresh, with one warning, and the candidates (and the poses and
gripper states that came with them) are segmented, not lost. A bag replayed into a
graph whose live driver keeps publishing therefore never takes over: its samples are
refused, with one warning for the whole replay, and the live stream goes on being labelled.

Values (docs/robustness.md): a wrench with a force beyond `max_force_n` or a moment
beyond `max_torque_nm`, and a pose that moves faster than `max_speed_m_s` from the
previous pose (over at least 100 ms: stamps jitter, a simulator resets), are no
measurement of a hand-guided tool and are refused with a warning.

Frames (there is no tf2 wheel: the pose and parameters are the frame source): the
wrench is in the base frame already, or, with `wrench_frame='sensor'`, in the sensor's
frame, fixed on the tool at `sensor_position`/`sensor_orientation` in the TCP frame the
pose describes. It is then rotated into the base frame and its moment moved to the TCP:
f' = R f, m' = R m + r x R f, with R = R_pose R_sensor and r = R_pose p_sensor, the
lever from the TCP to the sensor origin. `wrench_sign` -1 flips drivers that report the
wrench the robot exerts instead of the one it feels (the contract's convention).

The moment reference point: a model is trained with moments about one point, and the
simulator (so the shipped dataset and default model) measures them about the wrist flange
(0-5 cm behind it), not the TCP. `moment_point` (in the TCP frame; default the TCP
itself) moves the moment from the TCP to that point: m'' = m' - r_p x f', with
r_p = R_pose p_point. A base-frame wrench is taken to be about the TCP (franka's estimate
is about its stiffness frame, the TCP by default). docs/real_arms.md.

Signal conditioning (filtering, payload compensation, bias) plugs in as `conditioner`:
any callable `conditioner(t_ns, force, torque, orientation_xyzw) -> (force, torque)`
(numpy arrays of 3, 3 and 4 floats), applied to every joined sample once its wrench is in
the base frame at the TCP, before segmentation. None leaves the wrench as it is.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..samples import GRASP_UNKNOWN, Samples
from .segmentation import OnlineSegmenter, SegmentationParams

#: conditioner(t_ns, force(3), torque(3), orientation_xyzw(4)) -> (force, torque)
Conditioner = Callable[[int, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


#: Default limits of a plausible wrench: ten times what a hand-guided arm's wrist sensor
#: measures (a few hundred N, tens of Nm); beyond them a value is a fault, not a contact.
MAX_FORCE_N = 10000.0
MAX_TORQUE_NM = 1000.0
_SPEED_MIN_DT_S = 0.1  # the pose speed is measured over at least this long


@dataclass(frozen=True)
class JoinParams:
    """How the three sensor topics are joined (docs/real_arms.md)."""

    pose_tolerance_s: float = 0.1  # poses farther than this from a wrench stamp are not used
    gripper: bool = True  # False: no gripper source, every sample UNKNOWN
    gripper_max_age_s: float = 0.5  # a held gripper state older than this is UNKNOWN
    wrench_frame: str = 'base'  # 'base' or 'sensor'
    # Tuples of any length are taken and their lengths checked in __post_init__.
    sensor_position: tuple[float, ...] = (0.0, 0.0, 0.0)  # x y z in the TCP frame [m]
    sensor_orientation: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0)  # x y z w
    wrench_sign: float = 1.0  # -1 flips force and moment
    # Where the moments are expressed about, in the TCP frame [m]: (0, 0, 0) the TCP; the
    # shipped model's is the flange (e.g. (0, 0, -0.1034) behind a Franka Hand's TCP).
    moment_point: tuple[float, ...] = (0.0, 0.0, 0.0)
    max_pending: int = 5000  # wrench samples waiting for a pose, at most
    clock_jump_s: float = 1.0  # a stamp farther than this from the stream is another clock
    clock_confirm_samples: int = 20  # a new clock is followed after this many samples ...
    clock_confirm_s: float = 0.1  # ... spanning at least this long, none on the old clock
    # Live only (an arrival clock given): and the old clock unheard this long, by arrival.
    clock_quiet_s: float = 2.0
    max_force_n: float = MAX_FORCE_N  # |f| beyond this is no measurement: refused
    max_torque_nm: float = MAX_TORQUE_NM  # |m| beyond this is no measurement: refused
    max_speed_m_s: float = 10.0  # a pose faster than this from the previous one: refused

    def __post_init__(self) -> None:
        if self.wrench_frame not in ('base', 'sensor'):
            raise ValueError(f"wrench_frame must be 'base' or 'sensor', not {self.wrench_frame!r}")
        if self.wrench_sign not in (1.0, -1.0):
            raise ValueError(f'wrench_sign must be 1 or -1, not {self.wrench_sign:g}')
        if not self.pose_tolerance_s >= 0 or not self.gripper_max_age_s >= 0:
            raise ValueError('pose_tolerance_s and gripper_max_age_s must be >= 0')
        q = self.sensor_orientation
        if len(q) != 4 or not abs(math.sqrt(sum(x * x for x in q)) - 1.0) < 1e-3:
            raise ValueError('sensor_orientation must be a unit quaternion x y z w')
        if len(self.sensor_position) != 3:
            raise ValueError('sensor_position must be x y z')
        if len(self.moment_point) != 3:
            raise ValueError('moment_point must be x y z')
        if self.max_pending < 1:
            raise ValueError('max_pending must be >= 1')
        if not self.clock_jump_s > self.pose_tolerance_s:
            raise ValueError('clock_jump_s must be more than pose_tolerance_s')
        if self.clock_confirm_samples < 1 or not self.clock_confirm_s >= 0:
            raise ValueError('clock_confirm_samples must be >= 1 and clock_confirm_s >= 0')
        if not self.clock_quiet_s >= 0:
            raise ValueError('clock_quiet_s must be >= 0')
        if not (self.max_force_n > 0 and self.max_torque_nm > 0 and self.max_speed_m_s > 0):
            raise ValueError('max_force_n, max_torque_nm and max_speed_m_s must be positive')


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
        # quiet the old clock must keep before a new one is followed; None (offline: a
        # bag's or a file's samples come as fast as they are read) judges stamps alone.
        # Window times are seconds since `epoch_ns`. The default 0 gives absolute times,
        # which float64 holds to about 0.2 us today; None takes the first stamp seen,
        # which keeps them exact to the nanosecond (what the segmenter node publishes).
        self.epoch_ns = epoch_ns
        self.segmenter = OnlineSegmenter(params)
        self.conditioner = conditioner
        self.join = join
        self.max_pending = join.max_pending if max_pending is None else max_pending
        self._tol_ns = round(join.pose_tolerance_s * 1e9)
        self._grip_age_ns = round(join.gripper_max_age_s * 1e9)
        self._sensor = join.wrench_frame == 'sensor'
        self._sign = join.wrench_sign
        self._move = any(x != 0.0 for x in join.moment_point)
        self._wrench: list[tuple] = []  # waiting for a pose: (stamp, force, torque), sorted
        self._pose_t: list[int] = []  # recent poses, sorted by stamp
        self._pose_v: list[tuple] = []  # (position, orientation) of each
        self._grip_t: list[int] = []
        self._grip_v: list[tuple] = []
        self._last_ns: int | None = None  # stamp of the newest segmented sample
        self._first_ns: int | None = None  # stamp of the first segmented sample
        self._frames: dict[str, str] = {}  # the frame_id each topic has shown
        self._warnings: list[tuple[str, str]] = []
        self._grip_state = 'fresh'  # or 'stale': warn once when it goes stale
        self._pose_missing = False  # warned that samples go without a pose
        self._pose_ready: int | None = None  # newest pose stamp before this message
        self._jump_ns = round(join.clock_jump_s * 1e9)
        self._confirm_ns = round(join.clock_confirm_s * 1e9)
        self._ref_ns: int | None = None  # newest wrench stamp taken on the current clock
        self._cand: list[tuple] = []  # wrench samples on a candidate new clock
        self._arrival = arrival_clock
        self._quiet_ns = round(join.clock_quiet_s * 1e9)
        self._heard_ns: int | None = None  # arrival of the newest wrench on the current clock
        self._refused_ns: int | None = None  # newest stamp refused as on another clock
        # Poses and gripper states on another clock than the current one, for a new clock.
        self._side: dict[str, tuple[list, list]] = {'pose': ([], []), 'gripper': ([], [])}
        self._prev_pose: tuple | None = None  # (stamp, position) of the last pose received
        self._truncated = 0  # the segmenter's count of windows cut at the maximum, seen
        self.clock_changes = 0  # times the stream moved to a new clock
        self.samples = 0  # samples segmented
        self.dropped = 0  # messages or samples dropped as bad

    # One method per topic; each returns the windows the new message closed.
    def add_wrench(
        self, stamp_ns: int, force, torque, frame_id: str | None = None
    ) -> list[Samples]:
        stamp_ns = int(stamp_ns)
        force, torque = tuple(force), tuple(torque)
        if not _finite(force + torque):
            return self._drop(
                'nan', f'wrench at {stamp_ns * 1e-9:.6f} s has NaN or infinite values'
            )
        j = self.join
        if _norm(force) > j.max_force_n or _norm(torque) > j.max_torque_nm:
            return self._drop(
                'limit',
                f'wrench at {stamp_ns * 1e-9:.6f} s beyond the plausible |f| {j.max_force_n:g} N '
                f'or |m| {j.max_torque_nm:g} Nm (parameters max_force_n, max_torque_nm)',
            )
        if frame_id is not None:
            self._check_frame('wrench', frame_id)
        if self._ref_ns is not None and abs(stamp_ns - self._ref_ns) > self._jump_ns:
            return self._candidate(stamp_ns, force, torque)
        if self._arrival is not None:
            self._heard_ns = self._arrival()
        self._refuse_candidates()
        return self._accept_wrench(stamp_ns, force, torque)

    def _accept_wrench(self, stamp_ns: int, force: tuple, torque: tuple) -> list[Samples]:
        if self._last_ns is not None and stamp_ns <= self._last_ns:
            what = 'repeats' if stamp_ns == self._last_ns else 'is older than'
            return self._drop(
                'order',
                f'wrench stamp {stamp_ns * 1e-9:.6f} s {what} the last segmented sample '
                f'({self._last_ns * 1e-9:.6f} s)',
            )
        if self.epoch_ns is None:
            self.epoch_ns = stamp_ns
        if self._ref_ns is None or stamp_ns > self._ref_ns:
            self._ref_ns = stamp_ns
        if self._last_ns is None and self._pose_t and self._pose_t[0] - stamp_ns > self._jump_ns:
            # The first wrench of a stream, and the poses kept are all on a later clock:
            # theirs (not those of a new clock, kept from just before its first sample).
            for kept in (self._pose_t, self._pose_v, self._grip_t, self._grip_v):
                kept.clear()
            self._pose_ready = None
        w = self._wrench
        if w and stamp_ns <= w[-1][0]:
            k = bisect.bisect_left(w, stamp_ns, key=_stamp)
            if k < len(w) and w[k][0] == stamp_ns:
                return self._drop('order', f'second wrench with stamp {stamp_ns * 1e-9:.6f} s')
            w.insert(k, (stamp_ns, force, torque))
            self._warn('reorder', 'wrench messages arrive out of stamp order; reordered')
        else:
            w.append((stamp_ns, force, torque))
        return self._step()

    def add_pose(
        self, stamp_ns: int, position, orientation, frame_id: str | None = None
    ) -> list[Samples]:
        stamp_ns, position, orientation = int(stamp_ns), tuple(position), tuple(orientation)
        if not _finite(position + orientation):
            return self._drop('nan', f'pose at {stamp_ns * 1e-9:.6f} s has NaN or infinite values')
        n2 = sum(x * x for x in orientation)
        if not 0.5 < n2 < 1.5:
            return self._drop('nan', f'pose at {stamp_ns * 1e-9:.6f} s is no unit quaternion')
        prev, self._prev_pose = self._prev_pose, (stamp_ns, position)
        if prev is not None and 0 < abs(stamp_ns - prev[0]) <= self._jump_ns:
            # Over at least 100 ms: pose stamps jitter, a simulated arm is reset between demos.
            dt = max(abs(stamp_ns - prev[0]) * 1e-9, _SPEED_MIN_DT_S)
            speed = math.dist(position, prev[1]) / dt
            if speed > self.join.max_speed_m_s:
                return self._drop(
                    'limit',
                    f'pose at {stamp_ns * 1e-9:.6f} s moved at {speed:.3g} m/s from the one '
                    f'before, beyond the plausible {self.join.max_speed_m_s:g} m/s (parameter '
                    'max_speed_m_s)',
                )
        if frame_id is not None:
            self._check_frame('pose', frame_id)
        if self._far(self._pose_t, stamp_ns):
            self._side_insert('pose', stamp_ns, (position, orientation))
            return []
        if not self._insert('pose', self._pose_t, self._pose_v, stamp_ns, (position, orientation)):
            return []
        if len(self._pose_t) > self.max_pending:  # the wrench stopped: bounded memory
            del self._pose_t[0], self._pose_v[0]
        return self._step()

    def add_gripper(self, stamp_ns: int, width: float, grasp_status: int) -> list[Samples]:
        stamp_ns = int(stamp_ns)
        width, status = float(width), int(grasp_status)
        if math.isinf(width) or (math.isnan(width) and status != GRASP_UNKNOWN):
            return self._drop(
                'nan', f'gripper at {stamp_ns * 1e-9:.6f} s has a NaN width with a known grasp'
            )
        if self._far(self._grip_t, stamp_ns):
            self._side_insert('gripper', stamp_ns, (width, status))
            return []
        kept = self._insert('gripper', self._grip_t, self._grip_v, stamp_ns, (width, status))
        if kept and len(self._grip_t) > self.max_pending:
            del self._grip_t[0], self._grip_v[0]
        return self._step()

    def flush(self) -> list[Samples]:
        """End of stream: segment what can be, give up the rest, close the open window."""
        # No pose after the last samples will come: those within the tolerance of the
        # last pose keep it.
        self._refuse_candidates()  # too few to tell a new clock from a fault
        out = self._emit_ready(self._last_ns_bound() if self._pose_t else None)
        if self._wrench:
            n = len(self._wrench)
            self._wrench.clear()
            self._drop('pose', f'{n} wrench samples at the end never got a pose after them')
        w = self.segmenter.flush()
        return out + ([w] if w is not None else [])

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

    def keyed_warnings(self) -> list[tuple[str, str]]:
        """Problems found since the last call, as (kind, text): kinds for rate limiting."""
        out, self._warnings = self._warnings, []
        return out

    # -- time: the clock the stream is on (module docstring) -------------------------------
    def _far(self, ts: list, stamp_ns: int) -> bool:
        # On another clock: far from its own topic's newest (a pose may lag the wrench by
        # seconds in a fast replay) and from the wrench (a pose resuming after a pause).
        j = self._jump_ns
        return (
            bool(ts)
            and abs(stamp_ns - ts[-1]) > j
            and (self._ref_ns is None or abs(stamp_ns - self._ref_ns) > j)
        )

    def _side_insert(self, topic: str, stamp_ns: int, value) -> None:
        ts, vs = self._side[topic]
        k = bisect.bisect_left(ts, stamp_ns)
        if k < len(ts) and ts[k] == stamp_ns:
            return
        ts.insert(k, stamp_ns)
        vs.insert(k, value)
        if len(ts) > self.max_pending:
            del ts[0], vs[0]

    def _candidate(self, stamp_ns: int, force: tuple, torque: tuple) -> list[Samples]:
        c = self._cand
        if c and not 0 < stamp_ns - c[-1][0] <= self._jump_ns:
            self._refuse_candidates()  # not one clock with those before: start again
        c.append((stamp_ns, force, torque))
        if len(c) > self.max_pending:
            del c[0]
            self.dropped += 1
        # Live, also the old clock must have gone quiet by arrival: a bag beside a driver
        # that stalls for a moment, or a player that catches up in a burst after a busy
        # core held it back (seconds of its stamps at once), must not take over. Stamps
        # cannot tell those from a new clock; arrivals can. `max_pending` candidates with
        # no sample of the old clock among them need no more (a bag looped at 20x): none
        # are held beyond that bound, so none are dropped for it.
        quiet = (
            self._arrival is None
            or self._heard_ns is None
            or len(c) >= self.max_pending
            or self._arrival() - self._heard_ns >= self._quiet_ns
        )
        span = c[-1][0] - c[0][0]
        if len(c) >= self.join.clock_confirm_samples and span >= self._confirm_ns and quiet:
            return self._new_clock()
        return []

    def _refuse_candidates(self) -> None:
        c = self._cand
        if not c:
            return
        self.dropped += len(c)
        seen, self._refused_ns = self._refused_ns, c[-1][0]
        if seen is not None and 0 <= c[0][0] - seen <= self._jump_ns:
            # The clock refused just before goes on (a bag beside the live stream): one
            # warning for it, not one per sample.
            c.clear()
            return
        self._warn(
            'clock',
            f'{len(c)} wrench sample(s) stamped {(c[0][0] - self._ref_ns) * 1e-9:+.6g} s from '
            f'the stream (at {c[0][0] * 1e-9:.6f} s) refused: an isolated jump, not a new clock '
            '(parameters clock_jump_s, clock_confirm_samples, clock_confirm_s, clock_quiet_s); '
            'more samples following these on their clock are refused without a warning',
        )
        c.clear()

    def _new_clock(self) -> list[Samples]:
        """The candidates are confirmed: close the open window, start afresh on their clock."""
        c, self._cand = self._cand, []
        old = self._ref_ns
        assert old is not None  # candidates are judged against a reference stamp
        out = self.flush()
        lo, hi = c[0][0] - self._jump_ns, c[-1][0] + self._jump_ns
        for topic, ts, vs in (
            ('pose', self._pose_t, self._pose_v),
            ('gripper', self._grip_t, self._grip_v),
        ):
            side_t, side_v = self._side[topic]
            # Those of the new clock: around the candidates (the side also keeps those of
            # refused ones, or of a bag played beside the live stream).
            k, e = bisect.bisect_left(side_t, lo), bisect.bisect_right(side_t, hi)
            ts[:], vs[:] = side_t[k:e], side_v[k:e]
            side_t.clear()
            side_v.clear()
        self._last_ns = self._first_ns = self._ref_ns = self._pose_ready = None
        self._heard_ns = self._arrival() if self._arrival is not None else None
        self._refused_ns = None
        self._grip_state = 'fresh'
        self._pose_missing = False
        self.clock_changes += 1
        self._warn(
            'clock',
            f'wrench stamps jumped {(c[0][0] - old) * 1e-9:+.6g} s (from {old * 1e-9:.6f} s to '
            f'{c[0][0] * 1e-9:.6f} s): a restarted driver, a bag played again or a /clock '
            'reset; the open window is closed and the stream starts afresh on the new clock',
        )
        for stamp, force, torque in c:
            out += self._accept_wrench(stamp, force, torque)
        return out

    def _warn(self, key: str, text: str) -> None:
        self._warnings.append((key, text))

    def _drop(self, key: str, text: str) -> list[Samples]:
        self.dropped += 1
        self._warn(key, text + '; dropped')
        return []

    def _check_frame(self, topic: str, frame_id: str) -> None:
        seen = self._frames.setdefault(topic, frame_id)
        if seen != frame_id:
            self._frames[topic] = frame_id
            self._warn(
                'frame',
                f'{topic} frame_id changed from {seen!r} to {frame_id!r} mid-stream; the '
                f'wrench is still taken as in the {self.join.wrench_frame} frame (parameter '
                'wrench_frame)',
            )

    def _insert(self, topic: str, ts: list, vs: list, stamp_ns: int, value) -> bool:
        if ts and ts[-1] - stamp_ns > self._jump_ns:
            # Not far (`_far`): on the wrench's clock, the ones kept are on an old one.
            ts.clear()
            vs.clear()
        if not ts or stamp_ns > ts[-1]:
            ts.append(stamp_ns)
            vs.append(value)
            return True
        k = bisect.bisect_left(ts, stamp_ns)
        if k < len(ts) and ts[k] == stamp_ns:
            self._drop('order', f'second {topic} message with stamp {stamp_ns * 1e-9:.6f} s')
            return False
        if ts[-1] - stamp_ns > self._tol_ns:
            self._drop(
                'order',
                f'{topic} stamp {stamp_ns * 1e-9:.6f} s is more than the tolerance older than '
                f'the newest ({ts[-1] * 1e-9:.6f} s)',
            )
            return False
        ts.insert(k, stamp_ns)
        vs.insert(k, value)
        self._warn('reorder', f'{topic} messages arrive out of stamp order; reordered')
        return True

    def _last_ns_bound(self) -> int:
        return max(self._pose_t[-1], self._wrench[-1][0]) if self._wrench else self._pose_t[-1]

    def _step(self) -> list[Samples]:
        # A pose releases the samples before it one message later: the messages of one
        # stamp often come wrench, pose, gripper, and so the gripper of the sample's own
        # stamp is held when it is segmented (the same gripper state as an exact join).
        out = self._emit_ready(self._pose_ready)
        self._pose_ready = self._pose_t[-1] if self._pose_t else None
        return out

    def _emit_ready(self, newest_pose: int | None) -> list[Samples]:
        """Segment, in stamp order, the wrench samples that have a pose at or after them."""
        out = []
        w = self._wrench
        k = 0
        while k < len(w) and newest_pose is not None and w[k][0] <= newest_pose:
            stamp, force, torque = w[k]
            k += 1
            pose = self._pose_at(stamp)
            if pose is None:
                self.dropped += 1
                self._pose_lost(
                    f'no pose within the tolerance of the wrench at {stamp * 1e-9:.6f} s'
                )
                continue
            self._pose_missing = False
            window = self._segment(stamp, force, torque, *pose)
            if window is not None:
                out.append(window)
        if k:
            del w[:k]
            self._prune()
        over = len(w) - self.max_pending
        if over > 0:
            # The pose stopped: keep memory bounded, give up the oldest.
            del w[:over]
            self.dropped += over
            self._pose_lost(
                f'no pose after {w[0][0] * 1e-9:.6f} s: more than {self.max_pending} wrench '
                'samples waiting'
            )
        return out

    def _pose_lost(self, text: str) -> None:
        # One warning until a sample has a pose again; the count is in `dropped`.
        if not self._pose_missing:
            self._pose_missing = True
            self._warn('pose', text + '; samples dropped until the pose returns')

    def _prune(self) -> None:
        # Keep the messages a later wrench sample can still use: from the last one at or
        # before the newest segmented sample on (within the tolerance, a late wrench
        # sample is older than that, but then it is dropped anyway).
        last = self._last_ns
        if last is None:
            return
        for ts, vs in ((self._pose_t, self._pose_v), (self._grip_t, self._grip_v)):
            k = bisect.bisect_right(ts, last) - 2
            if k > 0:
                del ts[:k], vs[:k]

    def _pose_at(self, stamp: int):
        ts = self._pose_t
        k = bisect.bisect_left(ts, stamp)
        if k == len(ts):  # after the last pose (end of stream): hold it, if close enough
            return self._pose_v[-1] if stamp - ts[-1] <= self._tol_ns else None
        t1 = ts[k]
        if t1 == stamp:
            return self._pose_v[k]
        if k == 0:  # before the first pose kept: only the one after, if close enough
            return self._pose_v[0] if t1 - stamp <= self._tol_ns else None
        t0 = ts[k - 1]
        if t1 - stamp > self._tol_ns or stamp - t0 > self._tol_ns:
            near = k if t1 - stamp <= stamp - t0 else k - 1
            return self._pose_v[near] if abs(ts[near] - stamp) <= self._tol_ns else None
        (p0, q0), (p1, q1) = self._pose_v[k - 1], self._pose_v[k]
        a = (stamp - t0) / (t1 - t0)
        return (
            (p0[0] + a * (p1[0] - p0[0]), p0[1] + a * (p1[1] - p0[1]), p0[2] + a * (p1[2] - p0[2])),
            slerp(q0, q1, a),
        )

    def _gripper_at(self, stamp: int) -> tuple[float, int]:
        ts = self._grip_t
        if not self.join.gripper:
            return math.nan, GRASP_UNKNOWN
        k = bisect.bisect_right(ts, stamp) - 1  # newest at or before the stamp
        if k < 0 and ts and ts[0] - stamp <= self._grip_age_ns:
            k = 0  # none before it yet (start of stream): the first one, if close
        if k >= 0 and abs(stamp - ts[k]) <= self._grip_age_ns:
            if self._grip_state == 'stale':
                self._grip_state = 'fresh'
            return self._grip_v[k]
        assert self._first_ns is not None  # set by _segment before it asks
        since = ts[-1] if ts and ts[-1] < stamp else self._first_ns
        if self._grip_state == 'fresh' and stamp - since > self._grip_age_ns:
            # Not at the start of a stream, where the first gripper message may still come.
            self._grip_state = 'stale'
            last = f'the last at {ts[-1] * 1e-9:.6f} s' if ts else 'none yet'
            self._warn(
                'gripper',
                f'no gripper state within {self.join.gripper_max_age_s:g} s of '
                f'{stamp * 1e-9:.6f} s ({last}); grasp UNKNOWN until it returns',
            )
        return math.nan, GRASP_UNKNOWN

    def _segment(self, stamp, force, torque, position, orientation) -> Samples | None:
        if self._sensor or self._sign != 1.0 or self._move:
            force, torque = self._to_base(force, torque, position, orientation)
        if self.conditioner is not None:
            force, torque = self.conditioner(
                stamp, np.array(force), np.array(torque), np.array(orientation)
            )
        if self._first_ns is None:
            self._first_ns = stamp
        width, status = self._gripper_at(stamp)
        self._last_ns = stamp
        self.samples += 1
        window = self.segmenter.push(
            (stamp - self.epoch_ns) * 1e-9, position, orientation, force, torque, width, status
        )
        if self.segmenter.truncated != self._truncated:
            self._truncated = self.segmenter.truncated
            s = self.segmenter
            self._warn(
                'max_window',
                f'a contact held longer than {s.max_window_s:g} s or {s.max_window_samples} '
                f'samples: window closed at {stamp * 1e-9:.6f} s and a new one started '
                '(parameters max_window_s, max_window_samples)',
            )
        return window

    def _to_base(self, force, torque, position, orientation):
        s = self._sign
        f = (s * force[0], s * force[1], s * force[2])
        m = (s * torque[0], s * torque[1], s * torque[2])
        j = self.join
        if self._sensor:
            q = quat_mul(orientation, j.sensor_orientation)
            f = rotate(q, f)
            m = rotate(q, m)
            m = _add_cross(m, rotate(orientation, j.sensor_position), f, 1.0)  # to the TCP
        if self._move:
            m = _add_cross(m, rotate(orientation, j.moment_point), f, -1.0)  # to the point
        return f, m


def sensor_to_base(force, torque, orientation, join: JoinParams) -> tuple[np.ndarray, np.ndarray]:
    """A sensor-frame wrench in the base frame, its moment about the join's
    `moment_point` (the TCP by default), as the join does (for tests and tools;
    `orientation` is the TCP's, x y z w)."""
    seg = StreamSegmenter(join=join)
    f, m = seg._to_base(tuple(force), tuple(torque), (0.0, 0.0, 0.0), tuple(orientation))
    return np.array(f), np.array(m)


def base_to_sensor(force, torque, orientation, join: JoinParams) -> tuple[tuple, tuple]:
    """The inverse of `sensor_to_base`: what a sensor mounted as `join` says it measures
    when the base-frame wrench about the join's `moment_point` is (force, torque) (for
    simulating one)."""
    m_tcp = _add_cross(torque, rotate(orientation, join.moment_point), force, 1.0)
    m = _add_cross(m_tcp, rotate(orientation, join.sensor_position), force, -1.0)
    q = quat_mul(orientation, join.sensor_orientation)
    qi = (-q[0], -q[1], -q[2], q[3])
    s = join.wrench_sign
    f_s, m_s = rotate(qi, force), rotate(qi, m)
    return tuple(s * x for x in f_s), tuple(s * x for x in m_s)


def quat_mul(a, b) -> tuple[float, float, float, float]:
    """Hamilton product a * b of x y z w quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def rotate(q, v) -> tuple[float, float, float]:
    """v rotated by the unit quaternion q (x y z w)."""
    x, y, z, w = q
    vx, vy, vz = v
    # t = 2 q_vec x v; v' = v + w t + q_vec x t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + y * tz - z * ty,
        vy + w * ty + z * tx - x * tz,
        vz + w * tz + x * ty - y * tx,
    )


def slerp(q0, q1, a: float) -> tuple[float, float, float, float]:
    """Spherical linear interpolation of unit quaternions, the short way round."""
    d = q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3]
    if d < 0.0:
        q1, d = (-q1[0], -q1[1], -q1[2], -q1[3]), -d
    if d > 0.9995:  # nearly the same: linear, renormalised (slerp's limit)
        q = [q0[i] + a * (q1[i] - q0[i]) for i in range(4)]
    else:
        th = math.acos(d)
        s = math.sin(th)
        w0, w1 = math.sin((1.0 - a) * th) / s, math.sin(a * th) / s
        q = [w0 * q0[i] + w1 * q1[i] for i in range(4)]
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def _add_cross(m, r, f, sign: float) -> tuple[float, float, float]:
    """m + sign * (r x f)."""
    return (
        m[0] + sign * (r[1] * f[2] - r[2] * f[1]),
        m[1] + sign * (r[2] * f[0] - r[0] * f[2]),
        m[2] + sign * (r[0] * f[1] - r[1] * f[0]),
    )


def _stamp(entry: tuple) -> int:
    return entry[0]


def _norm(v: tuple) -> float:
    return math.hypot(v[0], v[1], v[2])  # no overflow on the way for 1e300


def _finite(values: tuple) -> bool:
    return all(math.isfinite(x) for x in values)
