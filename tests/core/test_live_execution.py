"""A task program on a live stream (core/execution/live.py, the kroco-executor node's
core): nothing acts before a wrench and a pose have come, a sample that is not finite or
a stream that stops makes it hold (no wrench, the latest pose) with the runner's clock
standing still, and an abort holds at once and ends the program for good."""

from __future__ import annotations

import math

import numpy as np

from kroco_ros.core.execution import Move, Program
from kroco_ros.core.execution.live import LiveExecution, program_problems
from kroco_ros.core.instances import SkillInstance

DOWN_Q = (1.0, 0.0, 0.0, 0.0)
PERIOD_NS = 4_000_000  # 250 Hz
START = np.array([0.5, 0.0, 0.10])
GOAL = np.array([0.5, 0.0, 0.05])  # 5 cm down: 0.5 s at 10 cm/s


class Stream:
    """Samples at 250 Hz, the node's clock 1 ms after each stamp, the tool where the
    last command put it (a perfect position controller)."""

    def __init__(self, live: LiveExecution):
        self.live, self.ns, self.p = live, 10**18, START.copy()
        self.commands = []

    def sample(self, force=(0.0, 0.0, 0.0), pose_ok=True):
        self.ns += PERIOD_NS
        now = self.ns + 1_000_000
        pos = self.p if pose_ok else (math.nan, 0.0, 0.0)
        self.measured = self.p.copy()  # the pose this sample reports
        held = self.live.on_pose(now, tuple(pos), DOWN_Q)
        cmd = self.live.on_wrench(now, self.ns, force, (0.0, 0.0, 0.0))
        cmd = held or cmd
        if cmd is not None:
            self.p = cmd.position.copy()
            self.commands.append(cmd)
        return cmd

    def silence(self, seconds: float):
        """No samples for `seconds`; the node's watchdog ticks every 50 ms."""
        out = []
        for _ in range(round(seconds / 0.05)):
            self.ns += 50_000_000
            cmd = self.live.on_tick(self.ns + 1_000_000)
            if cmd is not None:
                out.append(cmd)
        return out


def _move_program() -> Program:
    return Program([Move(GOAL, np.array(DOWN_Q))])


def test_nothing_acts_before_a_wrench_and_a_pose_nor_before_a_driver_listens():
    live = LiveExecution(_move_program())
    assert live.on_wrench(1, 1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) is None  # no pose yet
    live.on_pose(2, tuple(START), DOWN_Q)
    assert live.on_wrench(3, 3, (0.0,) * 3, (0.0,) * 3, may_start=False) is None
    assert live.status()['state'] == 'waiting' and not live.started
    cmd = live.on_wrench(4, 4, (0.0,) * 3, (0.0,) * 3)
    assert cmd is not None and np.allclose(cmd.position, START, atol=1e-6)
    assert live.status() == {
        'state': 'running',
        'step': 1,
        'steps': 1,
        'kind': 'move',
        'phase': '',
        'reason': '',
    }


def test_a_sample_that_is_not_finite_holds_with_no_wrench_and_the_next_carries_on():
    warnings = []
    live = LiveExecution(_move_program(), warn=lambda kind, text: warnings.append(kind))
    s = Stream(live)
    for _ in range(50):
        s.sample()
    hold = s.sample(force=(math.nan, 0.0, 0.0))
    before = s.measured
    assert np.allclose(hold.position, before) and not hold.force.any()
    assert live.status()['state'] == 'holding'
    s.sample(pose_ok=False)  # a NaN pose: held as well
    s.sample(force=(math.nan, 0.0, 0.0))
    s.sample(force=(math.nan, 0.0, 0.0))
    assert warnings == ['wrench', 'pose', 'wrench']  # each new reason, not each sample
    nxt = s.sample()
    step = np.linalg.norm(nxt.position - before)
    assert 0.0 < step < 0.002  # on from where it held, not ahead by the samples lost
    assert live.status()['state'] == 'running'
    while not live.ended:
        s.sample()
    assert live.outcome == 'done'


def test_a_stream_that_stops_holds_once_and_the_clock_stands_still_until_it_returns():
    live = LiveExecution(_move_program(), input_timeout_s=0.1)
    s = Stream(live)
    for _ in range(40):  # 0.16 s of a 0.5 s move
        s.sample()
    where = s.measured
    held = s.silence(1.0)
    assert len(held) == 1 and not held[0].force.any()
    assert np.allclose(held[0].position, where)
    assert live.status()['reason'] == 'no wrench for 0.1 s'
    nxt = s.sample()
    assert np.linalg.norm(nxt.position - where) < 0.002  # no jump of a second's travel
    n = 1
    while not live.ended:
        s.sample()
        n += 1
    assert live.outcome == 'done'
    assert n * PERIOD_NS * 1e-9 > 0.3  # the rest of the move, not cut short by the pause


def test_an_abort_holds_at_once_and_nothing_is_commanded_after_it():
    lines = []
    live = LiveExecution(_move_program(), log=lines.append)
    s = Stream(live)
    for _ in range(30):
        s.sample()
    hold = live.abort('stop button')
    assert np.allclose(hold.position, s.measured) and not hold.force.any() and not hold.torque.any()
    assert live.ended and live.outcome == 'aborted' and 'stop button' in live.reason
    assert s.sample() is None and live.on_tick(s.ns + 10**9) is None
    assert live.abort('again') is None
    assert lines[-1] == 'aborted: step 1 (move): stop button'
    assert live.status()['state'] == 'aborted'


def test_an_abort_before_the_start_ends_the_program_without_a_command():
    live = LiveExecution(_move_program())
    assert live.abort('not now') is None
    assert live.ended and live.outcome == 'aborted'
    live.on_pose(1, tuple(START), DOWN_Q)
    assert live.on_wrench(2, 2, (0.0,) * 3, (0.0,) * 3) is None


def test_the_lag_is_counted_in_sample_periods_behind_the_quickest():
    live = LiveExecution(_move_program())
    s = Stream(live)
    for _ in range(20):
        s.sample()
    s.ns += PERIOD_NS  # one sample handled 3 periods late
    live.on_pose(s.ns, tuple(s.p), DOWN_Q)
    live.on_wrench(s.ns + 13_000_000, s.ns, (0.0,) * 3, (0.0,) * 3)
    lag = live.lag()
    assert lag['min_ms'] == 1.0 and lag['max_ms'] == 13.0 and lag['max_behind_samples'] == 3.0


def test_the_lags_kept_are_bounded_and_the_extremes_counted_over_all(monkeypatch):
    from kroco_ros.core.execution import live as live_module

    monkeypatch.setattr(live_module, 'LAGS_KEPT', 5)  # a node runs for hours at 1 kHz
    live = LiveExecution(_move_program())
    s = Stream(live)
    s.sample()
    s.ns += PERIOD_NS  # an early sample handled 3 periods late, then 19 on time
    live.on_pose(s.ns, tuple(s.p), DOWN_Q)
    live.on_wrench(s.ns + 13_000_000, s.ns, (0.0,) * 3, (0.0,) * 3)
    for _ in range(19):
        s.sample()
    lag = live.lag()
    assert len(live.lags_ns) == 5 and lag['samples'] == 21
    assert lag['max_ms'] == 13.0 and lag['median_ms'] == lag['p99_ms'] == 1.0


def test_a_program_that_cannot_run_to_its_end_is_found_before_it_starts():
    assert program_problems(Program([])) == ['the program has no steps']
    no_force = SkillInstance(
        3, 'press', task_position=[0.5, 0.0, 0.0], contact_normal=[0.0, 0.0, 1.0]
    )
    squeeze = SkillInstance(4, 'squeeze')
    problems = program_problems(Program([Move(GOAL, np.array(DOWN_Q)), no_force, squeeze]))
    assert problems[0] == 'step 2 (press): no force'
    assert problems[1].startswith('step 3 (squeeze): no controller for squeeze')
