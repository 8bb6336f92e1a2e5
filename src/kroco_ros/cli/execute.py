"""`kroco execute PROGRAM`: run a task program (docs/execution.md) in the simulator, on a
scene that may be changed from where it was taught (`--move`, `--yaw`, `--friction`,
`--stiffness`), through the commanded driver's in-process path (no ROS graph).

Prints each step's outcome (a skill's force held, its peak) and exits 0 when every step
was done, 1 when one failed (its reason printed), 2 for bad input.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from kroco_ros.cli import CliError

MAX_MOVE_M = 0.05  # the executor's clearance (6 cm) covers an object moved this far
MAX_TURN_DEG = 15.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('program', metavar='PROGRAM', help='a task program (YAML)')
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
    parser.add_argument('--seed', type=int, default=0, help='the scene and sensor draw')
    parser.add_argument(
        '--max-s', type=float, default=120.0, help='stop after this much simulated time [s]'
    )


def _change(args):
    from kroco_ros.sim.teaching.execute import SceneChange

    if args.random_change:
        return SceneChange.random(np.random.default_rng(args.seed))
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
    return SceneChange(tuple(move.tolist()), args.yaw, args.tilt, args.friction, args.stiffness)


def _placed(program, environment: str, tool: str, seed: int):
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


def run(args: argparse.Namespace) -> int:
    from kroco_ros.core.execution import ProgramError, read_program
    from kroco_ros.nodes.params import COMMANDED_ENVIRONMENTS, TOOLS
    from kroco_ros.sim.teaching.execute import run_program

    try:
        program = read_program(args.program)
    except ProgramError as e:
        raise CliError(str(e)) from None
    env = args.environment or program.scene.get('environment') or 'table'
    tool = args.tool or program.scene.get('tool') or 'gripper'
    if env not in COMMANDED_ENVIRONMENTS:
        raise CliError(f'no environment {env!r} (there are: {", ".join(COMMANDED_ENVIRONMENTS)})')
    if tool not in TOOLS:
        raise CliError(f'no tool {tool!r} (there are: {", ".join(TOOLS)})')
    change = _change(args)
    if args.at_work_point:
        program = _placed(program, env, tool, args.seed)
    print(f'executing {args.program} ({len(program.steps)} steps) in {env} with the {tool}')
    print(f'  the scene {change.describe()}')
    result = run_program(program, env, tool, change, seed=args.seed, max_s=args.max_s)
    runner = result.runner
    assert runner is not None
    for r in runner.results:
        line = f'  step {r.index + 1} {r.kind}: {r.outcome} ({r.t_end - r.t_start:.1f} s)'
        ctl = r.controller
        if ctl is not None:
            held = ctl.phase_forces('skill', settle_s=0.2)
            if len(held) and np.isfinite(ctl.set_force):
                line += (
                    f', force {np.median(held):.2f} N (set {ctl.set_force:.2f}, '
                    f'{held.min():.2f}..{held.max():.2f})'
                )
            if r.kind == 'touch' and r.outcome == 'done':
                stop = max(ctl.phase_forces('approach').max(), ctl.phase_forces('retreat').max())
                line += f', stopped at {stop:.2f} N (threshold {ctl.contact_threshold:.2f})'
            line += f', peak {r.peak_force:.1f} N'
        if r.reason:
            line += f': {r.reason}'
        print(line)
    if not runner.ended:
        print(f'stopped after --max-s {args.max_s:g} s at step {runner.index + 1}')
        return 1
    print(f'{runner.outcome}' + (f': {runner.reason}' if runner.reason else ''))
    return 0 if runner.outcome == 'done' else 1
