"""`kroco launch --execute PROGRAM`: the graph that runs a task program (docs/execution.md
"The executor node"): the simulated driver commanded (`teacher:=none`, in the program's
scene, changed as `kroco execute` changes it: --move, --yaw, ...) and kroco-executor
running the program against it, each its own process. Everything is checked here first,
so a program that does not load is one line (exit 2) before any process starts. No
subcommand: cli/launch.py calls it."""

from __future__ import annotations

from pathlib import Path

from kroco_ros.cli import CliError
from kroco_ros.cli.scene_change import (
    SCENE_OPTIONS,
    add_scene_arguments,
    placed,
    program_scene,
    scene_change,
)

#: The launch options that do not apply to the execution graph.
NOT_WITH_EXECUTE = ('skills', 'rate', 'model', 'profile', 'no_driver', 'watch', 'policy')


def add_execute_arguments(p) -> None:
    """`kroco launch --execute PROGRAM` and the scene options that go with it."""
    p.add_argument(
        '--execute',
        metavar='PROGRAM',
        help='start the execution graph instead: the driver commanded (teacher none) in the '
        "program's scene, changed by the options below, and kroco-executor running PROGRAM "
        '(kroco instances --program) against it; it ends when the program ends, 0 when every '
        'step was done (docs/execution.md)',
    )
    add_scene_arguments(p.add_argument_group('with --execute: the scene'))


def refuse_scene_options(args) -> None:
    """Scene options are for --execute only: one line naming them otherwise."""
    given = [
        f'--{k.replace("_", "-")}'
        for k, default in SCENE_OPTIONS.items()
        if getattr(args, k, default) != default
    ]
    if given:
        raise CliError(
            f'{", ".join(given)} {"needs" if len(given) == 1 else "need"} --execute PROGRAM'
        )


def execute_graph(args, workdir: str) -> tuple[dict[str, list[str]], str]:
    """The driver's and the executor's `--ros-args`, and a line saying what runs where.
    A program placed at the work point (--at-work-point) is written into `workdir`."""
    from kroco_ros.core.execution import ProgramError, read_program, write_program
    from kroco_ros.core.execution.live import program_problems

    clash = [
        f'--{n.replace("_", "-")}'
        for n in (*NOT_WITH_EXECUTE, 'conditioned_wrench')
        if getattr(args, n, None)
    ]
    if clash:
        raise CliError(f'--execute starts the execution graph: {", ".join(clash)} do not apply')
    try:
        program = read_program(args.execute)
    except ProgramError as e:
        raise CliError(str(e)) from None
    problems = program_problems(program)
    if problems:
        raise CliError(f'{args.execute}: {"; ".join(problems)}')
    env, tool = program_scene(program, args)
    seed = args.seed if args.seed is not None else 0
    change = scene_change(args, seed)
    path = Path(args.execute).resolve()
    if args.at_work_point:
        program = placed(program, env, tool, seed)
        path = Path(workdir) / 'program.yaml'
        write_program(path, program)
    dx, dy, dz = (float(v) for v in change.offset)
    driver = ['-p', 'teacher:=none', '-p', f'environment:={env}', '-p', f'tool:={tool}']
    driver += ['-p', 'wait_for_graph_s:=0.0', '-p', f'seed:={seed}']
    driver += ['-p', f'environment_offset:=[{dx}, {dy}, {dz}]']
    driver += ['-p', f'environment_yaw_deg:={float(change.yaw_deg)}']
    driver += ['-p', f'environment_tilt_deg:={float(change.tilt_deg)}']
    driver += ['-p', f'environment_friction:={float(change.friction or 0.0)}']
    driver += ['-p', f'environment_stiffness:={float(change.stiffness or 0.0)}']
    executor = ['-p', f'program_path:={path}', '-p', 'exit_when_done:=true']
    placed_note = ', placed at the work point' if args.at_work_point else ''
    note = (
        f'[kroco] executing {args.execute} ({len(program.steps)} steps{placed_note}) in '
        f'{env} with the {tool}; the scene {change.describe()}'
    )
    return {'driver': driver, 'executor': executor}, note
