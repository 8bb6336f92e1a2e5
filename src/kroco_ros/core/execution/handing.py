"""Hand-over: the robot holds the object out and lets go once a person pulls on it with
at least the taught threshold along the taught pull (docs/execution.md); never without
such a pull.

Phases: approach (standing still where the program's move left the tool, the force
tared, waiting for the pull), contact (the pull above the threshold for `PULL_SAMPLES`
samples in a row: the fingers open), retreat (standing while the fingers open, then
done). Nobody pulls within the time limit: failed, still holding (the program ends with
the object in the hand, which is what a robot that was not relieved of it should do).
"""

from __future__ import annotations

import math

import numpy as np

from ..instances.instance import SkillInstance
from .controllers import (
    APPROACH,
    CONTACT,
    DONE,
    RETREAT,
    Command,
    ExecutionLimits,
    Measured,
    SkillController,
    unit,
)

PULL_SAMPLES = 3  # the pull must stay above the threshold this many samples in a row
OPEN_S = 0.4  # [s] the fingers are given this long to open before the skill is done
OPEN = 0.0  # the gripper's command width: open


class HandOver(SkillController):
    skill = 'hand_over'

    def __init__(self, inst: SkillInstance, limits: ExecutionLimits | None = None):
        super().__init__(inst, limits)
        self.pull_dir = unit(inst.motion_direction)  # the force the person exerts on us
        self.threshold = float(inst.threshold)
        self._above = 0
        self.t_open = math.nan  # when the fingers were commanded open
        self.pulled = math.nan  # the pull measured then [N]

    def check(self) -> str:
        if not self.pull_dir.any():
            return 'no pull direction (motion_direction)'
        if not math.isfinite(self.threshold) or self.threshold <= 0:
            return 'no threshold'
        return ''

    def pressing(self, m: Measured) -> float:
        """The tared pull along the taught pull direction [N]."""
        return float((m.force - self.bias) @ self.pull_dir)

    def force_cap(self) -> float:
        return math.inf  # the person's pull is not ours to limit (max_force_n still is)

    def _approach(self, m: Measured) -> Command:
        """Stand where the tool is and wait for the pull."""
        still = Command(self.start_p.copy(), self.q.copy(), np.zeros(3), np.zeros(3))
        if m.t - self.t0 <= self.limits.tare_s:
            return still
        self._above = self._above + 1 if self.pressing(m) >= self.threshold else 0
        if self._above >= PULL_SAMPLES:
            self.t_open, self.pulled = m.t, self.pressing(m)
            self._enter(CONTACT, m)
            return self._contact(m)
        return still

    def _contact(self, m: Measured) -> Command:
        self._enter(RETREAT, m)
        return self._retreat(m)

    def _retreat(self, m: Measured) -> Command:
        """Open the fingers where the tool is, no wrench; done once given OPEN_S."""
        if m.t - self.t_phase >= OPEN_S:
            self.phase = DONE
        return Command(m.position.copy(), self.q.copy(), np.zeros(3), np.zeros(3), OPEN)

    def step(self, m: Measured) -> Command:
        cmd = super().step(m)
        if self.phase == APPROACH or math.isnan(self.t_open):
            return cmd
        # Once opened, every command keeps the fingers open (a fail or a hold too).
        return Command(cmd.position, cmd.orientation, cmd.force, cmd.torque, OPEN)
