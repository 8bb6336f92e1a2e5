"""From a skill instance to a robot that does it (docs/execution.md): one controller per
skill (a state machine with guarded moves, producing the command interface's target pose
and wrench), a task program and its runner. Knows only what a real robot would: the
instances, the measured wrench and pose; no ROS and no simulator here."""

from .controllers import Command, ExecutionLimits, Measured, SkillController
from .program import (
    Gripper,
    Move,
    Program,
    ProgramError,
    program_from_session,
    read_program,
    write_program,
)
from .runner import ProgramRunner, StepResult
from .skills import CONTROLLERS, make_controller

__all__ = [
    'CONTROLLERS',
    'Command',
    'ExecutionLimits',
    'Gripper',
    'Measured',
    'Move',
    'Program',
    'ProgramError',
    'ProgramRunner',
    'SkillController',
    'StepResult',
    'make_controller',
    'program_from_session',
    'read_program',
    'write_program',
]
