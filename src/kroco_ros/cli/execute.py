"""`kroco execute PROGRAM`: run a task program (docs/execution.md) in the simulator, on a
scene that may be changed from where it was taught (`--move`, `--yaw`, `--friction`,
`--stiffness`), through the commanded driver's in-process path (no ROS graph).

Prints each step's outcome (a skill's force held, its peak) and exits 0 when every step
was done, 1 when one failed (its reason printed), 2 for bad input.
"""

from __future__ import annotations

import argparse

from kroco_ros.cli import CliError
from kroco_ros.cli.scene_change import add_scene_arguments, placed, program_scene, scene_change


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('program', metavar='PROGRAM', help='a task program (YAML)')
    add_scene_arguments(parser)
    parser.add_argument('--seed', type=int, default=0, help='the scene and sensor draw')
    parser.add_argument(
        '--max-s', type=float, default=120.0, help='stop after this much simulated time [s]'
    )


def run(args: argparse.Namespace) -> int:
    from kroco_ros.core.execution import ProgramError, read_program
    from kroco_ros.core.execution.live import step_line
    from kroco_ros.sim.teaching.execute import run_program

    try:
        program = read_program(args.program)
    except ProgramError as e:
        raise CliError(str(e)) from None
    env, tool = program_scene(program, args)
    change = scene_change(args, args.seed)
    if args.at_work_point:
        program = placed(program, env, tool, args.seed)
    print(f'executing {args.program} ({len(program.steps)} steps) in {env} with the {tool}')
    print(f'  the scene {change.describe()}')
    result = run_program(program, env, tool, change, seed=args.seed, max_s=args.max_s)
    runner = result.runner
    assert runner is not None
    for r in runner.results:
        print('  ' + step_line(r, len(program.steps)))
    if not runner.ended:
        print(f'stopped after --max-s {args.max_s:g} s at step {runner.index + 1}')
        return 1
    print(f'{runner.outcome}' + (f': {runner.reason}' if runner.reason else ''))
    return 0 if runner.outcome == 'done' else 1
