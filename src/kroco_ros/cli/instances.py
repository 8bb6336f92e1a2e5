"""`kroco instances SOURCE -o FILE.yaml`: the skill instance of every contact window of a
dataset or a recording, as YAML (docs/skills.md); with `--program`, the task program of
the taught session instead (docs/execution.md: the windows in order, a move to each one's
approach and the gripper's changes between them), for `kroco execute`.

A dataset (.h5, KROCO layout): every entry is a window, its skill the entry's label, its
window id the entry's index. A recording (a rosbag2 directory): the windows `kroco label`
cuts, each with the skill the model labels it with, numbered 1, 2, ... as there.
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

from kroco_ros.cli import CliError
from kroco_ros.cli.options import add_profile_argument, sensor_config


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        'source', metavar='SOURCE', help='a KROCO-layout dataset (.h5) or a rosbag2 directory'
    )
    parser.add_argument(
        '-o', '--output', metavar='FILE', required=True, help='YAML file to write the instances to'
    )
    parser.add_argument(
        '--rate', type=float, default=50.0, help="a dataset's sample rate [Hz] (default 50)"
    )
    parser.add_argument(
        '--model',
        metavar='PATH',
        help='a recording: the skill model that labels it (default: the shipped model)',
    )
    parser.add_argument(
        '--namespace', default='', help='a recording: the namespace the graph ran in'
    )
    parser.add_argument(
        '--program',
        action='store_true',
        help='write a task program (docs/execution.md) for `kroco execute` instead',
    )
    parser.add_argument(
        '--entry',
        metavar='KEY',
        help='a dataset: only this entry (its key under /data; a program needs one)',
    )
    add_profile_argument(
        parser,
        help="a recording: the segmenter's sensor profile it was made with (default: the "
        "simulated driver's topics)",
    )


def run(args: argparse.Namespace) -> int:
    from kroco_ros.core.instances import extract, write_instances

    source = Path(args.source)
    if not source.exists():
        raise CliError(f'{source}: no such file or directory')
    scene: dict[str, str] = {}
    if source.is_dir():
        windows = _from_bag(args, source)
    else:
        windows = _from_dataset(args, source, scene)
    if args.program and not source.is_dir() and args.entry is None:
        raise CliError('a program from a dataset needs --entry KEY (one taught session)')
    instances, taught = [], []
    for window_id, skill, samples, version in windows:
        try:
            instances.append(extract(samples, skill, window_id, model_version=version))
        except ValueError as e:
            raise CliError(f'{source}: window {window_id}: {e}') from None
        taught.append((instances[-1], samples))
    try:
        if args.program:
            from kroco_ros.core.execution import program_from_session, write_program

            write_program(args.output, program_from_session(taught, scene=scene))
        else:
            write_instances(args.output, instances)
    except OSError as e:
        raise CliError(f'cannot write {args.output}: {e.strerror or e}') from None
    if args.program:
        print(f'a program of {len(instances)} skills written to {args.output}')
    _summary(instances, args.output)
    return 0


def _from_dataset(args, source: Path, scene: dict[str, str]):
    from kroco_ros.core.recognition.dataset import DatasetError, read_dataset

    try:
        ds = read_dataset(source, rate_hz=args.rate)
    except DatasetError as e:
        raise CliError(str(e)) from None
    for key, why in ds.skipped:
        print(f'warning: skipped {source}: /data/{key}: {why}', file=sys.stderr)
    if args.entry is not None:
        chosen = [it for it in ds.interactions if it.key == str(args.entry)]
        if not chosen:
            raise CliError(f'{source}: no entry {args.entry!r} under /data')
        scene.update(environment=chosen[0].environment, tool=chosen[0].tool)
        return [(int(it.key) if it.key.isdigit() else 0, it.skill, it.samples, 0) for it in chosen]
    return [
        (int(it.key) if it.key.isdigit() else k, it.skill, it.samples, 0)
        for k, it in enumerate(ds.interactions)
    ]


def _from_bag(args, source: Path):
    from kroco_ros.bags.errors import BagError
    from kroco_ros.bags.offline import label_bag
    from kroco_ros.core.recognition.model import SkillModel, default_model_path
    from kroco_ros.core.recognition.model_file import ModelError

    config = sensor_config(args.profile)
    try:
        model = SkillModel.load(args.model or default_model_path())
    except (ModelError, OSError) as e:
        raise CliError(f'cannot load the model: {e}') from None
    try:
        result = label_bag(source, model, namespace=args.namespace, config=config)
    except BagError as e:
        raise CliError(str(e)) from None
    for w in result.warnings[:20]:
        print(f'warning: {w}', file=sys.stderr)
    version = int(model.model_version)
    return [(w.id, w.skill, seg, version) for w, seg in zip(result.windows, result.segments)]


def _summary(instances, output) -> None:
    per = collections.Counter(i.skill for i in instances)
    missing = collections.Counter((i.skill, k) for i in instances for k in i.unknown)
    print(f'{len(instances)} skill instances written to {output}')
    for skill, n in sorted(per.items()):
        gaps = ', '.join(f'{k} {m}' for (s, k), m in sorted(missing.items()) if s == skill)
        print(f'  {skill:<16}{n:>5}' + (f'  unknown: {gaps}' if gaps else ''))
