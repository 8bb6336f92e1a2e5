"""Which clock the stream is on: the time rule of the sensor stamps (docs/robustness.md).

Time is measured against the reference: the newest wrench stamp taken on the current
clock. A wrench stamped within `clock_jump_s` of it is on the same clock: newer is the
normal case; older but after the last segmented sample is out of order and put back in
its place; older still is stale and dropped (both the join's, `join.py`). A wrench
farther than `clock_jump_s` from the reference, either way, is a candidate for a new
clock and is held, not segmented: an isolated one (ten years ahead, or one late message
of a bag) is refused as soon as the next sample on the current clock comes. The stream
moves to the new clock only when `clock_confirm_samples` candidates, each within
`clock_jump_s` after the one before and spanning at least `clock_confirm_s`, arrive with
no sample on the current clock between them, and, live, once the current clock has not
been heard for `clock_quiet_s` by arrival (a restarted driver, a bag played again, a
`/clock` reset, a sensor that resumes after a pause): then the open window is closed,
the stream starts afresh, with one warning, and the candidates (and the poses and
gripper states that came with them) are segmented, not lost. A bag replayed into a
graph whose live driver keeps publishing therefore never takes over: its samples are
refused, with one warning for the whole replay, and the live stream goes on being labelled.

A pose or gripper message far from both its topic's newest and the reference is on
another clock too: it is held aside for a new clock, and used only if one comes.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable

from .join import JoinParams, Problems


class StreamClock:
    """The reference, the candidates for a new clock, and the pose and gripper messages
    held aside for one; `changes` counts the times the stream moved to a new clock."""

    def __init__(
        self,
        join: JoinParams,
        max_pending: int,
        problems: Problems,
        arrival_clock: Callable[[], int] | None = None,
    ):
        # `arrival_clock` (live: time.monotonic_ns) times the messages' arrival, for the
        # quiet the old clock must keep before a new one is followed; None (offline: a
        # bag's or a file's samples come as fast as they are read) judges stamps alone.
        self.join = join
        self.max_pending = max_pending
        self.problems = problems
        self._jump_ns = round(join.clock_jump_s * 1e9)
        self._confirm_ns = round(join.clock_confirm_s * 1e9)
        self._quiet_ns = round(join.clock_quiet_s * 1e9)
        self._arrival = arrival_clock
        self.ref_ns: int | None = None  # newest wrench stamp taken on the current clock
        self.candidates: list[tuple] = []  # wrench samples on a candidate new clock
        self._heard_ns: int | None = None  # arrival of the newest wrench on the current clock
        self._refused_ns: int | None = None  # newest stamp refused as on another clock
        # Poses and gripper states on another clock than the current one, for a new clock.
        self.side: dict[str, tuple[list, list]] = {'pose': ([], []), 'gripper': ([], [])}
        self.changes = 0

    def current(self, stamp_ns: int) -> bool:
        """Whether a wrench stamp is on the current clock. If it is, the clock is heard
        (by arrival), the candidates before it are refused (no new clock) and the stamp
        becomes the reference if it is the newest."""
        ref = self.ref_ns
        if ref is not None and abs(stamp_ns - ref) > self._jump_ns:
            return False
        if self._arrival is not None:
            self._heard_ns = self._arrival()
        self.refuse_candidates()
        if ref is None or stamp_ns > ref:
            self.ref_ns = stamp_ns
        return True

    def far(self, ts: list, stamp_ns: int) -> bool:
        """Whether a pose or gripper stamp is on another clock, given its topic's stamps
        kept by the join."""
        # Far from its own topic's newest (a pose may lag the wrench by seconds in a fast
        # replay) and from the wrench (a pose resuming after a pause).
        j = self._jump_ns
        return (
            bool(ts)
            and abs(stamp_ns - ts[-1]) > j
            and (self.ref_ns is None or abs(stamp_ns - self.ref_ns) > j)
        )

    def hold(self, topic: str, stamp_ns: int, value) -> None:
        """Keep a pose or gripper message that is `far`, for a new clock."""
        ts, vs = self.side[topic]
        k = bisect.bisect_left(ts, stamp_ns)
        if k < len(ts) and ts[k] == stamp_ns:
            return
        ts.insert(k, stamp_ns)
        vs.insert(k, value)
        if len(ts) > self.max_pending:
            del ts[0], vs[0]

    def candidate(self, stamp_ns: int, force: tuple, torque: tuple) -> bool:
        """Hold a wrench sample that is not `current`; true when it confirms a new clock
        (then `change` moves to it)."""
        c = self.candidates
        if c and not 0 < stamp_ns - c[-1][0] <= self._jump_ns:
            self.refuse_candidates()  # not one clock with those before: start again
        c.append((stamp_ns, force, torque))
        if len(c) > self.max_pending:
            del c[0]
            self.problems.dropped += 1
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
        return len(c) >= self.join.clock_confirm_samples and span >= self._confirm_ns and quiet

    def refuse_candidates(self) -> None:
        """Drop the candidates held: too few, or interrupted, to be a new clock."""
        c = self.candidates
        if not c:
            return
        self.problems.dropped += len(c)
        seen, self._refused_ns = self._refused_ns, c[-1][0]
        if seen is not None and 0 <= c[0][0] - seen <= self._jump_ns:
            # The clock refused just before goes on (a bag beside the live stream): one
            # warning for it, not one per sample.
            c.clear()
            return
        self.problems.warn(
            'clock',
            f'{len(c)} wrench sample(s) stamped {(c[0][0] - self.ref_ns) * 1e-9:+.6g} s from '
            f'the stream (at {c[0][0] * 1e-9:.6f} s) refused: an isolated jump, not a new clock '
            '(parameters clock_jump_s, clock_confirm_samples, clock_confirm_s, clock_quiet_s); '
            'more samples following these on their clock are refused without a warning',
        )
        c.clear()

    def change(self) -> tuple[list[tuple], tuple[list, list], tuple[list, list]]:
        """Move to the confirmed new clock, once the old one's samples are all segmented:
        its wrench samples so far (stamp, force, torque), and its poses and gripper states
        (stamps, values) for the join."""
        c, self.candidates = self.candidates, []
        old = self.ref_ns
        assert old is not None  # candidates are judged against a reference stamp
        lo, hi = c[0][0] - self._jump_ns, c[-1][0] + self._jump_ns
        moved = []
        for topic in ('pose', 'gripper'):
            side_t, side_v = self.side[topic]
            # Those of the new clock: around the candidates (the side also keeps those of
            # refused ones, or of a bag played beside the live stream).
            k, e = bisect.bisect_left(side_t, lo), bisect.bisect_right(side_t, hi)
            moved.append((side_t[k:e], side_v[k:e]))
            side_t.clear()
            side_v.clear()
        # The candidates follow one another: each, taken in turn, becomes the reference.
        self.ref_ns = c[-1][0]
        self._heard_ns = self._arrival() if self._arrival is not None else None
        self._refused_ns = None
        self.changes += 1
        self.problems.warn(
            'clock',
            f'wrench stamps jumped {(c[0][0] - old) * 1e-9:+.6g} s (from {old * 1e-9:.6f} s to '
            f'{c[0][0] * 1e-9:.6f} s): a restarted driver, a bag played again or a /clock '
            'reset; the open window is closed and the stream starts afresh on the new clock',
        )
        return c, moved[0], moved[1]
