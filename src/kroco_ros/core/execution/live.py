"""A task program on a live sensor stream: the core of the `kroco-executor` node
(docs/execution.md "The executor node"), without ROS.

The runner (runner.py) takes one `Measured` sample and returns one `Command`; in the
simulator every sample comes, in order, finite. A live stream does not promise that, so
`LiveExecution` stands between the messages and the runner:

- Nothing is done before a wrench and a pose have both come (the runner must not act on
  no data), nor, in the node, before a driver subscribes to the commands.
- The wrench drives the sample clock (docs/contract.md "Sensor topics on real arms"): one
  runner step, and one command, per wrench, with the latest pose and gripper width.
- A wrench or pose that is not finite is not stepped on: the arm holds (the latest good
  pose, no wrench), with a warning, and the next good sample carries on.
- No wrench or no pose for `input_timeout_s` (the node's wall clock): it holds, once,
  until both come again. So does a wrench handled more than `input_timeout_s` later
  after its stamp than the quickest was (a node starved of its core): a force loop
  closed over old samples overshoots; it holds until the samples are fresh again.
- While it holds for bad or missing input the runner's clock stands still (`Measured.t`
  is the stamp less the time held), so a press does not count time without its force
  as held, and a move does not jump ahead when the samples return.
- An abort: a hold at once (no wrench, the latest pose), the program ends, and nothing is
  commanded after it. The runner's own end (done, failed) is its last command.
- Lag: per wrench, how far behind the node's clock the sample's stamp is when its
  command is made (the driver stamps on the same clock; a replayed bag does not).

A hold is a `Command` like the runner's; the node publishes what each call returns (None:
nothing to publish).
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable

import numpy as np

from ..instances.instance import SkillInstance
from .controllers import ABORTED, Command, ExecutionLimits, Measured
from .program import Program
from .runner import ProgramRunner, StepResult
from .skills import make_controller

WAITING, RUNNING, HOLDING = 'waiting', 'running', 'holding'
LAGS_KEPT = 100_000  # the lags kept for the percentiles: 100 s at 1 kHz
ZERO3 = np.zeros(3)


def _finite(values) -> bool:
    return all(map(math.isfinite, values))


class LiveExecution:
    """`program` run on a live stream (see the module doc). `warn(kind, text)` gets the
    warnings (the node rate-limits them), `log(text)` one line per step and the end."""

    def __init__(
        self,
        program: Program,
        limits: ExecutionLimits | None = None,
        input_timeout_s: float = 0.1,
        warn: Callable[[str, str], None] = lambda kind, text: None,
        log: Callable[[str], None] = lambda text: None,
    ):
        self.runner = ProgramRunner(program, limits)
        self.timeout_ns = round(input_timeout_s * 1e9)
        self.warn, self.log = warn, log
        self.pose: tuple[np.ndarray, np.ndarray] | None = None  # the latest good one
        self.width = math.nan
        self._pose_bad = False  # the latest pose was not finite
        self._pose_at = self._wrench_at = 0  # when each last came (node clock) [ns]
        self._t0: int | None = None  # the first stamp stepped on [ns]
        self._last_ns: int | None = None  # and the last
        self._paused_ns = 0  # time held for bad or missing input, off the runner's clock
        self._period_ns = 0  # the last step's sample period
        self.holding = ''  # why it holds for bad or missing input ('' it does not)
        self._held = False  # it held since the last step: the clock stood still
        self._aborted = ''
        self._logged = 0  # results logged
        self._end_logged = False
        self.samples = 0  # wrenches stepped on
        # Per wrench handled once started: now - stamp [ns]; the latest LAGS_KEPT for the
        # percentiles (a node runs for hours at 1 kHz), the count and extremes of all.
        self.lags_ns: collections.deque[int] = collections.deque(maxlen=LAGS_KEPT)
        self._lags = 0
        self._quickest: int | None = None  # the least of them [ns]
        self._slowest: int | None = None  # the most [ns]

    # ------------------------------------------------------------------ state
    @property
    def started(self) -> bool:
        return self._t0 is not None

    @property
    def ended(self) -> bool:
        return self.runner.ended or bool(self._aborted and not self.started)

    @property
    def outcome(self) -> str:
        """'' while it runs, then done, failed or aborted."""
        if self.runner.ended:
            return self.runner.outcome
        return ABORTED if self._aborted and not self.started else ''

    @property
    def reason(self) -> str:
        if self.runner.ended:
            return self.runner.reason
        return f'aborted before it started: {self._aborted}' if self.outcome else ''

    def status_key(self) -> tuple:
        """What `status()` depends on, cheaply: it changes when the status does."""
        r = self.runner
        return (self.outcome, self.holding, self.started, r.index, r.phase)

    def status(self) -> dict:
        """Where the program is: state (waiting, running, holding, done, failed,
        aborted), the step (1-based; 0 before the first), its kind and phase, why."""
        r = self.runner
        steps = r.program.steps
        k = min(r.index, len(steps) - 1)
        kind = ''
        if steps and self.started:
            s = steps[k]
            kind = s.skill if isinstance(s, SkillInstance) else type(s).__name__.lower()
        state = self.outcome or (HOLDING if self.holding else RUNNING if self.started else WAITING)
        return {
            'state': state,
            'step': k + 1 if self.started and steps else 0,
            'steps': len(steps),
            'kind': kind,
            'phase': r.phase if not self.outcome else '',
            'reason': self.reason or self.holding,
        }

    # ------------------------------------------------------------------ input
    def on_pose(self, now_ns: int, position, orientation) -> Command | None:
        self._pose_at = now_ns
        if not (_finite(position) and _finite(orientation)):
            self._pose_bad = True
            return self.hold_for('pose', 'a pose that is not finite')
        self._pose_bad = False
        self.pose = (np.array(position, dtype=float), np.array(orientation, dtype=float))
        return None

    def on_gripper(self, width: float) -> None:
        self.width = float(width)  # NaN: unknown, as GripperState says

    def on_wrench(
        self, now_ns: int, stamp_ns: int, force, torque, may_start: bool = True
    ) -> Command | None:
        """The command for this wrench sample (None: nothing to send)."""
        self._wrench_at = now_ns
        if self.ended:
            return None
        if not self.started and (self.pose is None or not may_start):
            return None  # waiting for data (and a driver): nothing acts yet
        if not (_finite(force) and _finite(torque)):
            return self.hold_for('wrench', 'a wrench that is not finite')
        if self._pose_bad:
            return self.hold_for('pose', 'a pose that is not finite')
        if now_ns - self._pose_at > self.timeout_ns:
            return self.hold_for('stale', f'no pose for {self.timeout_ns * 1e-9:g} s')
        if self._last_ns is not None and stamp_ns <= self._last_ns:
            self.warn('stamps', 'a wrench stamped no later than the last one: ignored')
            return None
        lag = now_ns - stamp_ns
        self.lags_ns.append(lag)
        self._lags += 1
        self._quickest = lag if self._quickest is None else min(self._quickest, lag)
        self._slowest = lag if self._slowest is None else max(self._slowest, lag)
        if lag - self._quickest > self.timeout_ns:
            limit = self.timeout_ns * 1e-9
            return self.hold_for('late', f'samples handled more than {limit:g} s late')
        if self.holding:
            self.warn('resumed', f'input good again after {self.holding}: carrying on')
            self.holding = ''
        assert self.pose is not None
        m = Measured(
            self._clock(stamp_ns),
            self.pose[0],
            self.pose[1],
            np.array(force, dtype=float),
            np.array(torque, dtype=float),
            self.width,
        )
        cmd = self.runner.step(m)
        self.samples += 1
        self._report()
        return cmd

    def _clock(self, stamp_ns: int) -> float:
        """The runner's time [s] of the sample stamped `stamp_ns`: standing still while
        it held (less one period: the held samples' place)."""
        if self._t0 is None or self._last_ns is None:
            self._t0 = stamp_ns
        elif self._held:
            self._paused_ns += max(stamp_ns - self._last_ns - self._period_ns, 0)
        else:
            self._period_ns = stamp_ns - self._last_ns
        self._held = False
        self._last_ns = stamp_ns
        return (stamp_ns - self._t0 - self._paused_ns) * 1e-9

    def on_tick(self, now_ns: int) -> Command | None:
        """The watchdog (the node's timer): a hold when the wrench or the pose stopped."""
        if not self.started or self.ended or self.holding:
            return None
        late = now_ns - self.timeout_ns
        if self._wrench_at < late or self._pose_at < late:
            which = 'wrench' if self._wrench_at < late else 'pose'
            return self.hold_for('stale', f'no {which} for {self.timeout_ns * 1e-9:g} s')
        return None

    def abort(self, reason: str) -> Command | None:
        """Stop at once: the program ends, and the hold (at the latest pose, no wrench)
        is returned to send now; nothing is commanded after it."""
        reason = reason or '(no reason given)'
        if self.ended:
            return None
        self._aborted = reason
        self.runner.abort(reason)
        if not self.started:
            self.log(f'aborted before it started: {reason}')
            return None
        pose = self.pose
        if pose is None:  # pragma: no cover - started implies a pose
            return None
        t = self._last_t()
        m = Measured(t, pose[0], pose[1], ZERO3, ZERO3, self.width)
        self.runner.step(m)  # the runner ends now (aborted), not at the next sample
        self._report()
        return Command(pose[0].copy(), pose[1].copy(), ZERO3.copy(), ZERO3.copy())

    def _last_t(self) -> float:
        if self._t0 is None or self._last_ns is None:
            return 0.0
        return (self._last_ns - self._t0 - self._paused_ns) * 1e-9

    def hold_for(self, kind: str, why: str) -> Command | None:
        """Hold (the latest good pose, no wrench) for bad or missing input, with a
        warning; the runner's clock stands still until a good sample."""
        if not self.started or self.ended or self.pose is None:
            return None
        self._held = True
        if why != self.holding:  # each new reason (the node limits how often per kind)
            self.warn(kind, f'{why}: holding the pose with no wrench until it is good again')
        self.holding = why
        p, q = self.pose
        return Command(p.copy(), q.copy(), ZERO3.copy(), ZERO3.copy())

    # ------------------------------------------------------------------ reports
    def _report(self) -> None:
        results = self.runner.results
        n = len(self.runner.program.steps)
        for r in results[self._logged :]:
            self.log(step_line(r, n))
        self._logged = len(results)
        if self.runner.ended and not self._end_logged:
            self._end_logged = True
            out = self.runner.outcome
            self.log(out + (f': {self.runner.reason}' if self.runner.reason else ''))

    def lag(self) -> dict:
        """How late the commands were made: the sample's stamp against the node's clock
        (min, median, 99th percentile of the last LAGS_KEPT, max [ms]), and how many sample periods (the last
        measured) the 99th percentile and the largest were behind the quickest. The
        simulated driver stamps a sample with the end of its period and runs ahead of
        the wall clock to it, so its quickest lag is about minus one period."""
        if not self.lags_ns or self._quickest is None or self._slowest is None:
            return {}
        a = np.asarray(self.lags_ns, dtype=float) * 1e-6
        lo, p99, hi = self._quickest * 1e-6, float(np.percentile(a, 99)), self._slowest * 1e-6
        out = {
            'samples': self._lags,
            'min_ms': round(lo, 2),
            'median_ms': round(float(np.median(a)), 2),
            'p99_ms': round(p99, 2),
            'max_ms': round(hi, 2),
        }
        period_ms = self._period_ns * 1e-6
        if period_ms > 0:
            out['p99_behind_samples'] = round((p99 - lo) / period_ms, 1)
            out['max_behind_samples'] = round((hi - lo) / period_ms, 1)
        return out


def program_problems(program: Program, limits: ExecutionLimits | None = None) -> list[str]:
    """Why the program cannot run to its end, found before it starts: no steps, a skill
    with no controller, an instance its controller cannot execute (no force, ...)."""
    if not program.steps:
        return ['the program has no steps']
    out = []
    for k, step in enumerate(program.steps):
        if not isinstance(step, SkillInstance):
            continue
        try:
            why = make_controller(step, limits).check()
        except ValueError as e:
            why = str(e)
        if why:
            out.append(f'step {k + 1} ({step.skill}): {why}')
    return out


def step_line(r: StepResult, steps: int) -> str:
    """One line for a step's end (the node's log, `kroco execute`'s output): its outcome
    and time; a skill's force held (median and range), a touch's stop, the peak."""
    line = f'step {r.index + 1}/{steps} {r.kind}: {r.outcome} ({r.t_end - r.t_start:.1f} s)'
    ctl = r.controller
    if ctl is not None:
        held = ctl.phase_forces('skill', settle_s=0.2)
        if len(held) and math.isfinite(ctl.set_force):
            line += (
                f', force {np.median(held):.2f} N (set {ctl.set_force:.2f}, '
                f'{held.min():.2f}..{held.max():.2f})'
            )
        if r.kind == 'touch' and r.outcome == 'done':
            stop = max(ctl.phase_forces('approach').max(), ctl.phase_forces('retreat').max())
            line += f', stopped at {stop:.2f} N (threshold {ctl.contact_threshold:.2f})'
        line += f', peak {r.peak_force:.1f} N'
    return line + (f': {r.reason}' if r.reason else '')
