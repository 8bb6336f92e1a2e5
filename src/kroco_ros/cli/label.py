"""`kroco label BAG`: segment and label a recording offline, without a ROS graph.

The same core code as the live segmenter and classifier (kroco_ros.bags.offline), so the
answer is the live graph's. Prints one line per contact window; `--json` writes them all.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace

from kroco_ros.cli import CliError
from kroco_ros.cli.options import (
    add_conditioning_arguments,
    add_profile_argument,
    conditioning_from_args,
    sensor_config,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', metavar='BAG', help='rosbag2 directory (MCAP or sqlite3)')
    parser.add_argument(
        '--model', metavar='PATH', help='skill model (.npz; default: the shipped default model)'
    )
    parser.add_argument(
        '--json', metavar='FILE', help="also write the windows as JSON ('-' for standard output)"
    )
    parser.add_argument(
        '--namespace', default='', help='namespace the graph ran in (topics /NAMESPACE/wrench ...)'
    )
    parser.add_argument(
        '--segment-only', action='store_true', help='cut windows only, do not load a model'
    )
    add_profile_argument(
        parser,
        help="the segmenter's sensor profile the recording was made with (topics, gripper "
        'source, wrench frame, thresholds: config/profiles/NAME.yaml or a path; default: '
        "the simulated driver's topics)",
    )
    parser.add_argument(
        '--force-threshold', type=float, metavar='N', help='default 2, or the profile'
    )
    parser.add_argument(
        '--torque-threshold', type=float, metavar='NM', help='default 0.3, or the profile'
    )
    parser.add_argument(
        '--gap',
        type=float,
        metavar='S',
        help='free-motion gaps shorter than S seconds are merged (default 0.25, or the profile)',
    )
    add_conditioning_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from kroco_ros.bags.errors import BagError
    from kroco_ros.bags.offline import label_bag

    config = sensor_config(args.profile)
    overrides = {
        'force_threshold': args.force_threshold,
        'torque_threshold': args.torque_threshold,
        'gap_s': args.gap,
    }
    try:
        params = replace(
            config.segmentation, **{k: v for k, v in overrides.items() if v is not None}
        )
    except ValueError as e:
        raise CliError(str(e)) from None
    if config.warning:
        print(f'warning: !! {config.warning}', file=sys.stderr)
    conditioning = conditioning_from_args(args)
    model = None
    if not args.segment_only:
        from kroco_ros.core.recognition.model import SkillModel, default_model_path
        from kroco_ros.core.recognition.model_file import ModelError

        try:
            model = SkillModel.load(args.model or default_model_path())
        except (ModelError, OSError) as e:
            raise CliError(f'cannot load the model: {e}') from None
    try:
        result = label_bag(
            args.bag,
            model,
            params,
            namespace=args.namespace,
            config=config,
            conditioning=conditioning,
        )
    except BagError as e:
        raise CliError(str(e)) from None
    to_stdout = args.json == '-'
    out = sys.stderr if to_stdout else sys.stdout
    _print_table(result, out, model is not None)
    for w in result.warnings[:20]:
        print(f'warning: {w}', file=sys.stderr)
    if len(result.warnings) > 20:
        print(f'warning: ... {len(result.warnings) - 20} more', file=sys.stderr)
    if args.json:
        doc = {
            'bag': str(args.bag),
            'numbering': 'offline, in order from 1',
            'samples': result.samples,
            'windows': [_jsonable(w.as_dict()) for w in result.windows],
        }
        text = json.dumps(doc, indent=2)
        if to_stdout:
            print(text)
        else:
            with open(args.json, 'w') as f:
                f.write(text + '\n')
    return 0


def _print_table(result, out, labelled: bool) -> None:
    has_truth = bool(result.annotations)
    has_live = bool(result.recorded_labels)
    t0 = result.windows[0].start if result.windows else 0.0
    print(
        f'{len(result.windows)} contact windows in {result.samples} samples; ids: offline '
        f"numbering in order; times: s after {t0:.3f} (the first window's header stamp)",
        file=out,
    )
    head = f'{"id":>4} {"start":>9} {"end":>9} {"dur":>6} {"n":>5}'
    if labelled:
        head += f'  {"skill":<16}{"conf":>5}{"novel":>6}'
    if has_truth:
        head += f'  {"truth":<16}'
    if has_live:
        head += f'  {"live":<16}'
    print(head.rstrip(), file=out)
    hits = 0
    for w in result.windows:
        line = (
            f'{w.id:>4} {w.start - t0:>9.3f} {w.end - t0:>9.3f} {w.end - w.start:>6.2f} '
            f'{w.samples:>5}'
        )
        if labelled:
            line += f'  {w.skill:<16}{w.confidence:>5.2f}{w.novelty:>6.2f}'
            line += ' ?' if w.unfamiliar else '  '  # unfamiliar: ask the teacher
        if has_truth:
            mark = '' if not labelled or not w.truth else (' ok' if w.truth == w.skill else ' x')
            line += f'  {(w.truth or "-") + mark:<16}'
            hits += labelled and w.truth == w.skill
        if has_live:
            line += f'  {w.live_skill or "-":<16}'
        print(line.rstrip(), file=out)
    if labelled and has_truth:
        n = sum(1 for w in result.windows if w.truth)
        if n:
            print(f'accuracy against annotations: {hits}/{n} = {hits / n:.1%}', file=out)


def _jsonable(d: dict) -> dict:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}
