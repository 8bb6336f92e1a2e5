"""What `kroco execute` (in process) and `kroco launch --execute` (the driver and
kroco-executor as processes) share: the program's scene and the options that change it
from where the program was taught (docs/execution.md "In the simulator"), and placing a
program taught on another robot's base at the scene's work point. No subcommand."""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from kroco_ros.cli import CliError

MAX_MOVE_M = 0.05  # the executor's clearance (6 cm) covers an object moved this far
MAX_TURN_DEG = 15.0


def add_scene_arguments(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    parser.add_argument(
        '--environment', help="the scene (default: the program's scene, else table)"
    )
    parser.add_argument('--tool', help="the tool (default: the program's, else gripper)")
    parser.add_argument(
        '--move',
        nargs=3,
        type=float,
        metavar=('DX', 'DY', 'DZ'),
        default=(0.0, 0.0, 0.0),
        help=f'move the environment by this much [m] (at most {MAX_MOVE_M:g} m)',
    )
    parser.add_argument(
        '--yaw', type=float, default=0.0, help='turn it about the vertical [deg] (at most 15)'
    )
    parser.add_argument(
        '--tilt', type=float, default=0.0, help='tilt it about the table x axis [deg] (at most 15)'
    )
    parser.add_argument('--friction', type=float, help="its surfaces' friction coefficient")
    parser.add_argument('--stiffness', type=float, help='its contact stiffness [N/m]')
    parser.add_argument(
        '--random-change',
        action='store_true',
        help='move and turn it at random (up to 5 cm and 15 degrees, from --seed)',
    )
    parser.add_argument(
        '--at-work-point',
        action='store_true',
        help="place the program (taught on another robot's base) so its first contact is "
        "at the scene's work point, on its top",
    )


#: The options above that change the scene, with their defaults (a launch without
#: --execute refuses them).
SCENE_OPTIONS = {
    'environment': None,
    'tool': None,
    'move': (0.0, 0.0, 0.0),
    'yaw': 0.0,
    'tilt': 0.0,
    'friction': None,
    'stiffness': None,
    'random_change': False,
    'at_work_point': False,
}


def program_scene(program, args) -> tuple[str, str]:
    """The environment and tool to run `program` in: the options', else the program's."""
    from kroco_ros.nodes.params import COMMANDED_ENVIRONMENTS, TOOLS

    env = args.environment or program.scene.get('environment') or 'table'
    tool = args.tool or program.scene.get('tool') or 'gripper'
    if env not in COMMANDED_ENVIRONMENTS:
        raise CliError(f'no environment {env!r} (there are: {", ".join(COMMANDED_ENVIRONMENTS)})')
    if tool not in TOOLS:
        raise CliError(f'no tool {tool!r} (there are: {", ".join(TOOLS)})')
    return env, tool


def scene_change(args, seed: int = 0):
    """The SceneChange the options ask for (sim/teaching/execute.py), checked."""
    if args.random_change:
        from kroco_ros.sim.teaching.execute import SceneChange

        return SceneChange.random(np.random.default_rng(seed))
    move = np.asarray(args.move, dtype=float)
    if not np.all(np.isfinite(move)) or np.linalg.norm(move) > MAX_MOVE_M + 1e-9:
        raise CliError(f'--move is at most {MAX_MOVE_M:g} m, got {np.linalg.norm(move):.3f} m')
    for name in ('yaw', 'tilt'):
        v = getattr(args, name)
        if not abs(v) <= MAX_TURN_DEG:
            raise CliError(f'--{name} is at most {MAX_TURN_DEG:g} degrees, got {v:g}')
    for name in ('friction', 'stiffness'):
        v = getattr(args, name)
        if v is not None and not v > 0:
            raise CliError(f'--{name} must be positive, got {v:g}')
    from kroco_ros.sim.teaching.execute import SceneChange  # PyBullet: after the checks

    return SceneChange(tuple(move.tolist()), args.yaw, args.tilt, args.friction, args.stiffness)


def placed(program, environment: str, tool: str, seed: int):
    """The program shifted so that its first skill's contact is at the work point's top."""
    from kroco_ros.core.commanding import CommandLimits, CommandMailbox
    from kroco_ros.core.execution import Move
    from kroco_ros.sim.teaching.commanded import CommandedSession

    if not program.skills:
        return program
    s = CommandedSession(CommandMailbox(CommandLimits()), environment, tool, seed=seed)
    try:
        work = s.env.centre + [0.0, 0.0, float(s.env.params.get('top', 0.0))]
    finally:
        s.close()
    shift = work - program.skills[0].task_position
    steps = [
        Move(st.position + shift, st.orientation, st.speed)
        if isinstance(st, Move)
        else (replace(st, task_position=st.task_position + shift) if hasattr(st, 'skill') else st)
        for st in program.steps
    ]
    return replace(program, steps=steps)
