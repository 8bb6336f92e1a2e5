"""Runs a task program step by step (docs/execution.md): free motions at a limited speed,
gripper commands, and each skill by its controller. One `step(measured)` a sample
returns the command to send; an abort or a failed step ends the program at once (the
arm holds where it is, no wrench)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry import rotvec_between, slerp
from ..instances.instance import SkillInstance
from .controllers import (
    ABORTED,
    DONE,
    FAILED,
    Command,
    ExecutionLimits,
    Measured,
    SkillController,
    hold,
)
from .program import Gripper, Move, Program
from .skills import make_controller

MOVE_TOL_M = 0.003  # a move is done within this of its pose
MOVE_TOL_RAD = 0.03
GRIPPER_S = 1.0  # [s] a gripper command is given this long
MOVE_SLACK_S = 3.0  # a move may take this much longer than at its speed
MOVE_FORCE_N = 10.0  # a free move measuring more (tared at its start): a collision, fails


@dataclass
class StepResult:
    """How one step went: `outcome` done, failed or aborted, with the reason."""

    index: int
    kind: str  # move, gripper or the skill's id
    outcome: str
    reason: str = ''
    t_start: float = 0.0
    t_end: float = 0.0
    peak_force: float = 0.0
    controller: SkillController | None = field(default=None, repr=False)


class ProgramRunner:
    def __init__(self, program: Program, limits: ExecutionLimits | None = None):
        self.program = program
        self.limits = limits or ExecutionLimits()
        self.index = 0
        self.results: list[StepResult] = []
        self.outcome = ''  # '' running, then done, failed or aborted
        self.reason = ''
        self._ctl: SkillController | None = None
        self._t_step = math.nan
        self._from: tuple[np.ndarray, np.ndarray] | None = None
        self._abort = ''
        self._tare = np.zeros(3)

    @property
    def ended(self) -> bool:
        return bool(self.outcome)

    @property
    def phase(self) -> str:
        """The current skill's phase (approach, contact, skill, retreat); '' otherwise."""
        return self._ctl.phase if self._ctl is not None else ''

    def abort(self, reason: str) -> None:
        """Stop at once: the next step holds the pose, and the program ends."""
        self._abort = reason or 'aborted'

    def _finish(self, m: Measured, outcome: str, reason: str = '', peak: float = 0.0) -> None:
        step = self.program.steps[self.index]
        kind = step.skill if isinstance(step, SkillInstance) else type(step).__name__.lower()
        self.results.append(
            StepResult(self.index, kind, outcome, reason, self._t_step, m.t, peak, self._ctl)
        )
        self._ctl, self._t_step, self._from = None, math.nan, None
        if outcome != DONE:
            self.outcome, self.reason = outcome, f'step {self.index + 1} ({kind}): {reason}'
        self.index += 1
        if not self.outcome and self.index >= len(self.program.steps):
            self.outcome = DONE

    def step(self, m: Measured) -> Command:
        if self.ended:
            return hold(m)
        if self._abort:
            if self._ctl is not None:
                self._ctl.abort(self._abort)
            self._finish(m, ABORTED, self._abort)
            return hold(m)
        step = self.program.steps[self.index]
        if math.isnan(self._t_step):
            self._t_step = m.t
            self._from = (m.position.copy(), m.orientation.copy())
            self._tare = m.force.copy()
            if isinstance(step, SkillInstance):
                try:
                    self._ctl = make_controller(step, self.limits)
                except ValueError as e:
                    self._finish(m, FAILED, str(e))
                    return hold(m)
        if isinstance(step, Move):
            return self._move(step, m)
        if isinstance(step, Gripper):
            return self._gripper(step, m)
        ctl = self._ctl
        assert ctl is not None
        cmd = ctl.step(m)
        if ctl.phase in (DONE, FAILED, ABORTED):
            self._finish(m, ctl.phase, ctl.reason, ctl.peak)
            return hold(m) if ctl.phase != DONE else cmd
        return cmd

    def _move(self, step: Move, m: Measured) -> Command:
        p0, q0 = self._from  # type: ignore[misc]
        speed = step.speed if math.isfinite(step.speed) else self.limits.max_speed
        speed = min(speed, self.limits.max_speed)
        dist = float(np.linalg.norm(step.position - p0))
        angle = float(np.linalg.norm(rotvec_between(q0, step.orientation)))
        span = max(dist / speed, angle / 0.5, 1e-3)  # 0.5 rad/s
        t = m.t - self._t_step
        s = min(t / span, 1.0)
        s = s * s * (3.0 - 2.0 * s)  # smooth start and stop
        cmd = Command(
            p0 + s * (step.position - p0), slerp(q0, step.orientation, s), np.zeros(3), np.zeros(3)
        )
        f = float(np.linalg.norm(m.force - self._tare))
        if f > MOVE_FORCE_N:
            self._finish(m, FAILED, f'{f:.1f} N in a free move (above {MOVE_FORCE_N:g} N)')
            return hold(m)
        near = np.linalg.norm(m.position - step.position) < MOVE_TOL_M
        turned = np.linalg.norm(rotvec_between(m.orientation, step.orientation)) < MOVE_TOL_RAD
        if t >= span and near and turned:
            self._finish(m, DONE)
        elif t > span + MOVE_SLACK_S:
            self._finish(m, FAILED, f'did not reach the pose within {span + MOVE_SLACK_S:.1f} s')
            return hold(m)
        return cmd

    def _gripper(self, step: Gripper, m: Measured) -> Command:
        p0, q0 = self._from  # type: ignore[misc]
        cmd = Command(p0, q0, np.zeros(3), np.zeros(3), opening=step.width)
        if m.t - self._t_step >= GRIPPER_S:
            self._finish(m, DONE)
        return cmd
