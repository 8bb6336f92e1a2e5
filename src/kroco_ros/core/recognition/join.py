"""Joining the three sensor topics into complete samples, with real timing.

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
gripper message within the tolerance), and dropped otherwise: so are wrench stamps that
go backwards past the last segmented sample or repeat, and samples with no pose within
the tolerance (a pose stream that stopped and resumed). Should the pose stop altogether,
the oldest of more than `max_pending` waiting samples is given up, so memory stays
bounded.

Which clock a stamp is on is `clock.py`'s rule; the join sees only the messages on the
stream's current clock, and those of a new one when the stream moves to it.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

from ..geometry import slerp_f
from ..parameters import Allowed, Integer, Items, Number, OneOf, ParameterError, check_fields
from ..samples import GRASP_UNKNOWN, Samples

#: Default limits of a plausible wrench: ten times what a hand-guided arm's wrist sensor
#: measures (a few hundred N, tens of Nm); beyond them a value is a fault, not a contact.
MAX_FORCE_N = 10000.0
MAX_TORQUE_NM = 1000.0


@dataclass(frozen=True)
class JoinParams:
    """How the three sensor topics are joined (docs/real_arms.md): the join's timing, the
    wrench's frame (`frames.py`), the clock rule (`clock.py`) and the value limits
    (checked by `stream.py`)."""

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

    # What each may be (core/parameters.py): the tolerances and clock times finite, up
    # to an hour (a day for a jump: beyond, a stamp is no clock of this stream); the
    # sensor within 10 m of the TCP (any arm's reach is less); the queues up to 10 s at
    # 10 kHz; the limits of a plausible reading up to 100 times their defaults.
    ALLOWED: ClassVar[dict[str, Allowed]] = {
        'pose_tolerance_s': Number(lo=0, hi=10),
        'gripper_max_age_s': Number(lo=0, hi=3600),
        'wrench_frame': OneOf(('base', 'sensor')),
        'sensor_position': Items(Number(lo=-10, hi=10), 3, 3),
        'sensor_orientation': Items(Number(lo=-1, hi=1), 4, 4),
        'wrench_sign': OneOf((1.0, -1.0)),
        'moment_point': Items(Number(lo=-10, hi=10), 3, 3),
        'max_pending': Integer(1, 100_000),
        'clock_jump_s': Number(above=0, hi=86_400),
        'clock_confirm_samples': Integer(1, 100_000),
        'clock_confirm_s': Number(lo=0, hi=3600),
        'clock_quiet_s': Number(lo=0, hi=3600),
        'max_force_n': Number(above=0, hi=100 * MAX_FORCE_N),
        'max_torque_nm': Number(above=0, hi=100 * MAX_TORQUE_NM),
        'max_speed_m_s': Number(above=0, hi=1000),
    }

    def __post_init__(self) -> None:
        check_fields(self)
        q = self.sensor_orientation
        if not abs(math.sqrt(sum(x * x for x in q)) - 1.0) < 1e-3:
            raise ParameterError('sensor_orientation', q, 'a unit quaternion x y z w')
        if not self.clock_jump_s > self.pose_tolerance_s:
            raise ParameterError(
                'clock_jump_s',
                self.clock_jump_s,
                f'more than pose_tolerance_s ({self.pose_tolerance_s:g})',
            )


class Problems:
    """What a stream refused since its caller last asked: warnings with a key (one per
    kind of problem, for the caller's rate limiter), and the count of messages or samples
    dropped as bad."""

    def __init__(self) -> None:
        self.warnings: list[tuple[str, str]] = []
        self.dropped = 0

    def warn(self, key: str, text: str) -> None:
        self.warnings.append((key, text))

    def drop(self, key: str, text: str) -> list[Samples]:
        """One message dropped, with its warning; no windows (for a `return`)."""
        self.dropped += 1
        self.warn(key, text + '; dropped')
        return []


#: sink(stamp_ns, force, torque, position, orientation, width, grasp_status): one complete
#: sample, as the join releases it; the window it closed, if any.
Sink = Callable[[int, tuple, tuple, tuple, tuple, float, int], Samples | None]


class TopicJoin:
    """The wrench, pose and gripper messages of one clock joined into complete samples,
    handed to `sink` in stamp order; each `add_` method and `flush` return the windows
    `sink` gave."""

    def __init__(self, join: JoinParams, max_pending: int, problems: Problems, sink: Sink):
        self.join = join
        self.max_pending = max_pending
        self.problems = problems
        self.sink = sink
        self._tol_ns = round(join.pose_tolerance_s * 1e9)
        self._grip_age_ns = round(join.gripper_max_age_s * 1e9)
        self._jump_ns = round(join.clock_jump_s * 1e9)
        self.wrench: list[tuple] = []  # waiting for a pose: (stamp, force, torque), sorted
        self.pose_t: list[int] = []  # recent poses, sorted by stamp
        self.pose_v: list[tuple] = []  # (position, orientation) of each
        self.grip_t: list[int] = []
        self.grip_v: list[tuple] = []
        self.last_ns: int | None = None  # stamp of the newest segmented sample
        self._first_ns: int | None = None  # stamp of the first segmented sample
        self._grip_state = 'fresh'  # or 'stale': warn once when it goes stale
        self._pose_missing = False  # warned that samples go without a pose
        self._pose_ready: int | None = None  # newest pose stamp before this message

    def restart(self, poses: tuple[list, list], grippers: tuple[list, list]) -> None:
        """Start afresh on a new clock with its poses and gripper states so far (stamps,
        values), once `flush` has released all of the old one."""
        (self.pose_t, self.pose_v), (self.grip_t, self.grip_v) = poses, grippers
        self.last_ns = self._first_ns = self._pose_ready = None
        self._grip_state = 'fresh'
        self._pose_missing = False

    def add_wrench(self, stamp_ns: int, force: tuple, torque: tuple) -> list[Samples]:
        if self.last_ns is not None and stamp_ns <= self.last_ns:
            what = 'repeats' if stamp_ns == self.last_ns else 'is older than'
            return self.problems.drop(
                'order',
                f'wrench stamp {stamp_ns * 1e-9:.6f} s {what} the last segmented sample '
                f'({self.last_ns * 1e-9:.6f} s)',
            )
        if self.last_ns is None and self.pose_t and self.pose_t[0] - stamp_ns > self._jump_ns:
            # The first wrench of a stream, and the poses kept are all on a later clock:
            # theirs (not those of a new clock, kept from just before its first sample).
            for kept in (self.pose_t, self.pose_v, self.grip_t, self.grip_v):
                kept.clear()
            self._pose_ready = None
        w = self.wrench
        if w and stamp_ns <= w[-1][0]:
            k = bisect.bisect_left(w, stamp_ns, key=_stamp)
            if k < len(w) and w[k][0] == stamp_ns:
                return self.problems.drop(
                    'order', f'second wrench with stamp {stamp_ns * 1e-9:.6f} s'
                )
            w.insert(k, (stamp_ns, force, torque))
            self.problems.warn('reorder', 'wrench messages arrive out of stamp order; reordered')
        else:
            w.append((stamp_ns, force, torque))
        return self._step()

    def add_pose(self, stamp_ns: int, position: tuple, orientation: tuple) -> list[Samples]:
        if not self._insert('pose', self.pose_t, self.pose_v, stamp_ns, (position, orientation)):
            return []
        if len(self.pose_t) > self.max_pending:  # the wrench stopped: bounded memory
            del self.pose_t[0], self.pose_v[0]
        return self._step()

    def add_gripper(self, stamp_ns: int, width: float, status: int) -> list[Samples]:
        kept = self._insert('gripper', self.grip_t, self.grip_v, stamp_ns, (width, status))
        if kept and len(self.grip_t) > self.max_pending:
            del self.grip_t[0], self.grip_v[0]
        return self._step()

    def flush(self) -> list[Samples]:
        """End of stream: release what can be, give up the rest."""
        # No pose after the last samples will come: those within the tolerance of the
        # last pose keep it.
        bound = None
        if self.pose_t:
            bound = max(self.pose_t[-1], self.wrench[-1][0]) if self.wrench else self.pose_t[-1]
        out = self._emit_ready(bound)
        if self.wrench:
            n = len(self.wrench)
            self.wrench.clear()
            self.problems.drop('pose', f'{n} wrench samples at the end never got a pose after them')
        return out

    def _insert(self, topic: str, ts: list, vs: list, stamp_ns: int, value) -> bool:
        if ts and ts[-1] - stamp_ns > self._jump_ns:
            # This message is on the stream's clock (`clock.py` holds those that are not):
            # the ones kept, far after it, are on an old one.
            ts.clear()
            vs.clear()
        if not ts or stamp_ns > ts[-1]:
            ts.append(stamp_ns)
            vs.append(value)
            return True
        k = bisect.bisect_left(ts, stamp_ns)
        if k < len(ts) and ts[k] == stamp_ns:
            self.problems.drop(
                'order', f'second {topic} message with stamp {stamp_ns * 1e-9:.6f} s'
            )
            return False
        if ts[-1] - stamp_ns > self._tol_ns:
            self.problems.drop(
                'order',
                f'{topic} stamp {stamp_ns * 1e-9:.6f} s is more than the tolerance older than '
                f'the newest ({ts[-1] * 1e-9:.6f} s)',
            )
            return False
        ts.insert(k, stamp_ns)
        vs.insert(k, value)
        self.problems.warn('reorder', f'{topic} messages arrive out of stamp order; reordered')
        return True

    def _step(self) -> list[Samples]:
        # A pose releases the samples before it one message later: the messages of one
        # stamp often come wrench, pose, gripper, and so the gripper of the sample's own
        # stamp is held when it is segmented (the same gripper state as an exact join).
        out = self._emit_ready(self._pose_ready)
        self._pose_ready = self.pose_t[-1] if self.pose_t else None
        return out

    def _emit_ready(self, newest_pose: int | None) -> list[Samples]:
        """Release, in stamp order, the wrench samples that have a pose at or after them."""
        out = []
        w = self.wrench
        k = 0
        while k < len(w) and newest_pose is not None and w[k][0] <= newest_pose:
            stamp, force, torque = w[k]
            k += 1
            pose = self._pose_at(stamp)
            if pose is None:
                self.problems.dropped += 1
                self._pose_lost(
                    f'no pose within the tolerance of the wrench at {stamp * 1e-9:.6f} s'
                )
                continue
            self._pose_missing = False
            if self._first_ns is None:
                self._first_ns = stamp
            width, status = self._gripper_at(stamp)
            self.last_ns = stamp
            window = self.sink(stamp, force, torque, pose[0], pose[1], width, status)
            if window is not None:
                out.append(window)
        if k:
            del w[:k]
            self._prune()
        over = len(w) - self.max_pending
        if over > 0:
            # The pose stopped: keep memory bounded, give up the oldest.
            del w[:over]
            self.problems.dropped += over
            self._pose_lost(
                f'no pose after {w[0][0] * 1e-9:.6f} s: more than {self.max_pending} wrench '
                'samples waiting'
            )
        return out

    def _pose_lost(self, text: str) -> None:
        # One warning until a sample has a pose again; the count is in `dropped`.
        if not self._pose_missing:
            self._pose_missing = True
            self.problems.warn('pose', text + '; samples dropped until the pose returns')

    def _prune(self) -> None:
        # Keep the messages a later wrench sample can still use: from the last one at or
        # before the newest segmented sample on (within the tolerance, a late wrench
        # sample is older than that, but then it is dropped anyway).
        last = self.last_ns
        if last is None:
            return
        for ts, vs in ((self.pose_t, self.pose_v), (self.grip_t, self.grip_v)):
            k = bisect.bisect_right(ts, last) - 2
            if k > 0:
                del ts[:k], vs[:k]

    def _pose_at(self, stamp: int):
        ts = self.pose_t
        k = bisect.bisect_left(ts, stamp)
        if k == len(ts):  # after the last pose (end of stream): hold it, if close enough
            return self.pose_v[-1] if stamp - ts[-1] <= self._tol_ns else None
        t1 = ts[k]
        if t1 == stamp:
            return self.pose_v[k]
        if k == 0:  # before the first pose kept: only the one after, if close enough
            return self.pose_v[0] if t1 - stamp <= self._tol_ns else None
        t0 = ts[k - 1]
        if t1 - stamp > self._tol_ns or stamp - t0 > self._tol_ns:
            near = k if t1 - stamp <= stamp - t0 else k - 1
            return self.pose_v[near] if abs(ts[near] - stamp) <= self._tol_ns else None
        (p0, q0), (p1, q1) = self.pose_v[k - 1], self.pose_v[k]
        a = (stamp - t0) / (t1 - t0)
        return (
            (p0[0] + a * (p1[0] - p0[0]), p0[1] + a * (p1[1] - p0[1]), p0[2] + a * (p1[2] - p0[2])),
            slerp_f(q0, q1, a),
        )

    def _gripper_at(self, stamp: int) -> tuple[float, int]:
        ts = self.grip_t
        if not self.join.gripper:
            return math.nan, GRASP_UNKNOWN
        k = bisect.bisect_right(ts, stamp) - 1  # newest at or before the stamp
        if k < 0 and ts and ts[0] - stamp <= self._grip_age_ns:
            k = 0  # none before it yet (start of stream): the first one, if close
        if k >= 0 and abs(stamp - ts[k]) <= self._grip_age_ns:
            if self._grip_state == 'stale':
                self._grip_state = 'fresh'
            return self.grip_v[k]
        assert self._first_ns is not None  # set by _emit_ready before it asks
        since = ts[-1] if ts and ts[-1] < stamp else self._first_ns
        if self._grip_state == 'fresh' and stamp - since > self._grip_age_ns:
            # Not at the start of a stream, where the first gripper message may still come.
            self._grip_state = 'stale'
            last = f'the last at {ts[-1] * 1e-9:.6f} s' if ts else 'none yet'
            self.problems.warn(
                'gripper',
                f'no gripper state within {self.join.gripper_max_age_s:g} s of '
                f'{stamp * 1e-9:.6f} s ({last}); grasp UNKNOWN until it returns',
            )
        return math.nan, GRASP_UNKNOWN


def _stamp(entry: tuple) -> int:
    return entry[0]
