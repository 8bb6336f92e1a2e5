"""The `kroco` command line: one subcommand a module in this package.

Each subcommand module defines `add_arguments(parser)` and `run(args) -> int`; they do
not import one another. What several share is in modules that are no subcommand:
`options` (`--profile`, the signal conditioning flags, how a dataset is read),
`calibration_input` (the sensor samples both calibrations read), `scene_change` (the
scene options of `kroco execute` and `kroco launch --execute`). Heavy imports wait
inside `run`, so `kroco --help` is fast and lists every subcommand.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# name -> one-line help. Order is the order in `kroco --help`.
_HELP: dict[str, str] = {
    'demo': (
        'run the live graph with the simulated teacher; print each '
        'recognised skill beside the truth and the accuracy at the end'
    ),
    'launch': 'start driver, segmenter and classifier as separate processes',
    'watch': 'print skill labels (and annotations, if any) from a running graph',
    'correct': "send the teacher's correction of a window's skill and wait for its receipt",
    'console': (
        'the teaching console: see each label as it arrives, accept or correct it with one key'
    ),
    'corrections': "export or inspect the teacher's stored corrections",
    'model': "show a running classifier's model, or roll it back to an earlier version",
    'simulate': (
        'simulate kinesthetic teaching; write a KROCO-layout dataset (and optionally a bag)'
    ),
    'plot': 'plot force, torque and position of demonstrations with contact shaded',
    'train': 'train a skill model on a KROCO-layout dataset',
    'evaluate': 'cross-validate a model on a KROCO-layout dataset',
    'bag': 'record, play and inspect rosbag2 recordings of the graph',
    'label': 'segment and label a recording offline, without a ROS graph',
    'instances': (
        'read the skill instance (task frame, set-points, path) of every window of a '
        'dataset or a recording into YAML'
    ),
    'execute': (
        'run a task program (from `kroco instances --program`) in the simulator, the '
        'scene changed from where it was taught'
    ),
    'calibrate-payload': (
        "identify a held tool's mass, centre of mass and the sensor bias from still poses"
    ),
    'calibrate': 'measure the noise floor of free motion and propose contact thresholds',
    'policy': (
        'learn the ball-in-box task from wrist torques and reproduce it '
        '(simulate, from-bag, rank, train, run, evaluate)'
    ),
    'teleop': 'tilt the ball-in-box by hand: a joystick (sensor_msgs/Joy) or the keys',
}
#: A subcommand lives in the module of its name (with _ for -), except these.
_MODULES = {'demo': 'launch'}
#: name -> (module in kroco_ros.cli, one-line help).
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    name: (_MODULES.get(name, name.replace('-', '_')), text) for name, text in _HELP.items()
}


class CliError(Exception):
    """A problem with what the user asked for: printed as one line, exit code 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='kroco',
        description='kroco_ros: recognise force-based robot skills while a person teaches '
        'a robot by hand.',
    )
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module, _name=name)
        mod = _load(module)
        if mod is not None:
            mod.add_arguments(p) if name != 'demo' else mod.add_demo_arguments(p)
    return parser


def _load(module: str):
    try:
        return importlib.import_module(f'{__name__}.{module}')
    except ModuleNotFoundError as e:
        if e.name == f'{__name__}.{module}':
            return None  # subcommand not written yet
        raise


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else argv
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
    except KeyboardInterrupt:
        # Ctrl-C while the graph is being started is a normal stop (see cli/launch.py).
        return 0 if words[:1] in (['launch'], ['demo']) else 130
    if not getattr(args, 'command', None):
        parser.print_help()
        return 0
    mod = _load(args._module)
    if mod is None:
        print(f'kroco {args._name}: not available in this version', file=sys.stderr)
        return 2
    runner = mod.run_demo if args._name == 'demo' else mod.run
    try:
        return int(runner(args) or 0)
    except CliError as e:
        print(f'kroco {args._name}: error: {e}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0 if args._name in ('launch', 'demo') else 130
    except BrokenPipeError:
        # `kroco ... | head`: the reader left; say nothing more (the Python docs' recipe).
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


if __name__ == '__main__':
    sys.exit(main())
