"""The driver's command interface without ROS (docs/contract.md "Commanding the arm"):
what a command may be, and the hand-over from the thread that receives commands (a node's
executor) to the one that steps the physics.

A `CommandMailbox` keeps the latest of each command: the target pose, the target wrench
(already limited in magnitude), the finger width, and the abort. Each `offer_*` is called
by the receiving thread and returns None when the command is taken, else the reason it was
not (a warning for the caller to log); `read()` is called by the physics thread once per
physics step and costs one lock and a tuple (docs/simulation.md "Commanding the simulated
arm" has the measured cost). An abort drops the wrench and the target; for `abort_hold_s`
after it every command is refused, and so is, after that, a stamped one stamped before it.

Times: `now` is a monotonic clock in seconds (the receive times, the wrench's timeout, the
abort's hold), `stamp_ns` and `now_ns` the node's clock in nanoseconds (a command's header
stamp is compared with when the abort came; a stamp of 0 is no stamp).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .geometry import rotvec_between, slerp


@dataclass(frozen=True)
class CommandLimits:
    """The limits of the command interface (defaults: the contract's)."""

    max_target_step_m: float = 0.05  # a target farther from the tool is moved this close
    max_target_step_rad: float = 0.3  # the same for its orientation
    max_force_n: float = 40.0  # |target force| is limited to this
    max_torque_nm: float = 4.0  # |target moment| to this
    command_timeout_s: float = 0.1  # the target wrench falls to zero after this long
    abort_hold_s: float = 0.5  # after an abort every command is refused for this long


class Commands(NamedTuple):
    """What the physics thread reads: `target_seq` and `abort_seq` count the targets and
    the aborts received (a new number: a new one to take), `target` is (position (3,),
    orientation (4,) x y z w) or None (none yet, or dropped by an abort), `wrench` (6,)
    force and moment (zeros once stale), `opening` the normalised finger width (0 open ..
    1 closed) or None (none yet)."""

    target_seq: int
    target: tuple[np.ndarray, np.ndarray] | None
    target_at: float
    wrench: np.ndarray
    opening: float | None
    abort_seq: int


ZERO_WRENCH = np.zeros(6)
ZERO_WRENCH.flags.writeable = False


def clamp_pose(
    position: np.ndarray,
    orientation: np.ndarray,
    tcp_position: np.ndarray,
    tcp_orientation: np.ndarray,
    max_m: float,
    max_rad: float,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """The target moved to within `max_m` and `max_rad` of the tool's pose, and whether it
    had to be (the position along the line to it, the orientation along the short arc)."""
    d = position - tcp_position
    dist = float(np.linalg.norm(d))
    clamped = False
    if dist > max_m:
        position = tcp_position + d * (max_m / dist)
        clamped = True
    angle = float(np.linalg.norm(rotvec_between(tcp_orientation, orientation)))
    if angle > max_rad:
        orientation = slerp(tcp_orientation, orientation, max_rad / angle)
        clamped = True
    return position, orientation, clamped


def limit_magnitude(v: np.ndarray, limit: float) -> tuple[np.ndarray, bool]:
    """`v` scaled down to |v| <= limit (its direction kept), and whether it had to be."""
    n = float(np.linalg.norm(v))
    return (v * (limit / n), True) if n > limit else (v, False)


def unit_quaternion(q) -> np.ndarray | None:
    """`q` (x y z w) normalised, or None when it is not finite or not near unit length
    (a quaternion of zeros is no orientation; one a little off is normalised)."""
    a = np.asarray(q, dtype=float)
    if a.shape != (4,) or not np.all(np.isfinite(a)):
        return None
    n = float(np.linalg.norm(a))
    return a / n if abs(n - 1.0) < 0.1 else None


class CommandMailbox:
    """The latest command of each kind, handed over under one lock; thread-safe."""

    def __init__(self, limits: CommandLimits, clock: Callable[[], float] = time.monotonic):
        self.limits = limits
        self.clock = clock
        self._lock = threading.Lock()
        self._target: tuple[np.ndarray, np.ndarray] | None = None
        self._target_seq = 0
        self._target_at = -math.inf
        self._wrench: np.ndarray = ZERO_WRENCH
        self._wrench_at = -math.inf
        self._opening: float | None = None
        self._abort_seq = 0
        self._abort_at = -math.inf  # monotonic
        self._abort_ns = -1  # the node's clock
        self.refused = 0  # commands refused (any reason), over the mailbox's life
        self.aborts = 0

    # ------------------------------------------------------------ receiving thread
    def _refusal(self, now: float, stamp_ns: int) -> str | None:
        since = now - self._abort_at
        if since < self.limits.abort_hold_s:
            return f'ignored: aborted {since:.2f} s ago (abort_hold_s {self.limits.abort_hold_s:g})'
        if stamp_ns and stamp_ns < self._abort_ns:
            return 'ignored: stamped before the last abort'
        return None

    def offer_target(self, position, orientation, stamp_ns: int = 0) -> str | None:
        p = np.asarray(position, dtype=float)
        q = unit_quaternion(orientation)
        if p.shape != (3,) or not np.all(np.isfinite(p)) or q is None:
            self.refused += 1
            return 'refused: not a finite position and unit quaternion; the last target holds'
        now = self.clock()
        with self._lock:
            why = self._refusal(now, stamp_ns)
            if why is None:
                self._target = (p, q)
                self._target_seq += 1
                self._target_at = now
        self.refused += why is not None
        return why

    def offer_wrench(self, force, torque, stamp_ns: int = 0) -> str | None:
        """Takes the wrench limited to max_force_n and max_torque_nm; the reason names the
        limit when it had to be (the wrench is taken all the same)."""
        f, m = np.asarray(force, dtype=float), np.asarray(torque, dtype=float)
        if (
            f.shape != (3,)
            or m.shape != (3,)
            or not (np.all(np.isfinite(f)) and np.all(np.isfinite(m)))
        ):
            self.refused += 1
            return 'refused: not a finite wrench; the target wrench is zero'
        f, f_lim = limit_magnitude(f, self.limits.max_force_n)
        m, m_lim = limit_magnitude(m, self.limits.max_torque_nm)
        now = self.clock()
        with self._lock:
            why = self._refusal(now, stamp_ns)
            if why is None:
                self._wrench = np.concatenate([f, m])
                self._wrench_at = now
        self.refused += why is not None
        if why is None and (f_lim or m_lim):
            return (
                f'limited to max_force_n {self.limits.max_force_n:g} N and max_torque_nm '
                f'{self.limits.max_torque_nm:g} Nm'
            )
        return why

    def offer_opening(self, width: float) -> str | None:
        w = float(width)
        if not 0.0 <= w <= 1.0:  # NaN too
            self.refused += 1
            return f'refused: the width {w!r} is not within 0 (open) and 1 (closed)'
        now = self.clock()
        with self._lock:
            why = self._refusal(now, 0)
            if why is None:
                self._opening = w
        self.refused += why is not None
        return why

    def abort(self, now_ns: int) -> None:
        """Drop the wrench and the target (the physics holds the pose it is at); refuse
        commands for abort_hold_s and those stamped before `now_ns`."""
        now = self.clock()
        with self._lock:
            self._abort_seq += 1
            self._abort_at = now
            self._abort_ns = max(self._abort_ns, int(now_ns))
            self._target = None
            self._wrench, self._wrench_at = ZERO_WRENCH, -math.inf
        self.aborts += 1

    def holding(self) -> bool:
        """Whether an abort's hold is on (other commands of a driver obey it too)."""
        return self.clock() - self._abort_at < self.limits.abort_hold_s

    # -------------------------------------------------------------- physics thread
    def read(self) -> Commands:
        """The commands as they are now: once per physics step."""
        with self._lock:
            seq, target, target_at = self._target_seq, self._target, self._target_at
            wrench, wrench_at = self._wrench, self._wrench_at
            opening, abort_seq = self._opening, self._abort_seq
        if wrench is not ZERO_WRENCH and self.clock() - wrench_at > self.limits.command_timeout_s:
            wrench = ZERO_WRENCH
        return Commands(seq, target, target_at, wrench, opening, abort_seq)
