"""`kroco simulate -o OUT.h5`: simulate kinesthetic teaching and write a KROCO-layout dataset.

Each demonstration (approach, contact, retreat) runs in its own PyBullet client, on as
many processes as `--jobs`; the file is the same whatever the number of jobs.
"""

from __future__ import annotations

import argparse

from . import CliError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..core.skills import SKILLS

    parser.add_argument('-o', '--output', required=True, help='dataset file to write (.h5)')
    parser.add_argument(
        '--skills',
        nargs='+',
        default=list(SKILLS),
        metavar='SKILL',
        help=f'skills to demonstrate (default: all eight: {" ".join(SKILLS)})',
    )
    parser.add_argument(
        '--per-skill',
        type=int,
        metavar='N',
        help="demonstrations per skill (default: the shipped dataset's, 100)",
    )
    parser.add_argument('--seed', type=int, default=0, help='random seed (default: 0)')
    parser.add_argument(
        '--jobs',
        type=int,
        metavar='J',
        help='worker processes (default: one per core)',
    )
    parser.add_argument(
        '--rate',
        type=float,
        default=50.0,
        metavar='HZ',
        help="sensor sample rate, 50-1000 Hz (default: 50, the dataset's own; "
        'higher rates are box-filtered down to 50 Hz)',
    )
    parser.add_argument(
        '--physics-hz',
        type=float,
        default=None,
        metavar='HZ',
        help='physics rate (default: 1000, where the teacher is tuned and tested; '
        'lower is cheaper but less checked)',
    )
    parser.add_argument(
        '--bag',
        metavar='DIR',
        default=None,
        help='also write the whole stream (every demonstration, back to back, '
        'at --rate) with the annotations as a rosbag2 (MCAP) to DIR',
    )
    parser.add_argument(
        '--float64', action='store_true', help='store float64 (default: float32, half the size)'
    )
    parser.add_argument('--quiet', action='store_true', help='no progress bar')


def _check(args: argparse.Namespace) -> list[str]:
    from ..core.skills import UnknownSkillError, skill_id

    try:
        skills = list(dict.fromkeys(skill_id(s) for s in args.skills))
    except UnknownSkillError as e:
        raise CliError(str(e)) from None
    if args.per_skill is not None and args.per_skill < 1:
        raise CliError(f'--per-skill must be at least 1, got {args.per_skill}')
    if args.jobs is not None and args.jobs < 1:
        raise CliError(f'--jobs must be at least 1, got {args.jobs}')
    if not 50.0 <= args.rate <= 1000.0:
        raise CliError(f'--rate must be within 50 and 1000 Hz, got {args.rate:g}')
    if args.physics_hz is not None and not 200.0 <= args.physics_hz <= 4000.0:
        raise CliError(f'--physics-hz must be within 200 and 4000 Hz, got {args.physics_hz:g}')
    if args.bag is not None:
        from pathlib import Path

        if Path(args.bag).exists():
            raise CliError(f'--bag {args.bag} exists already; a recording never overwrites')
    return skills


def run(args: argparse.Namespace) -> int:
    skills = _check(args)  # before the slow PyBullet import

    import time

    import numpy as np
    from tqdm import tqdm

    from ..core.recognition.dataset import write_dataset
    from ..sim.teaching.generate import DEFAULT_PER_SKILL, generate
    from ..sim.teaching.session import PHYSICS_HZ

    physics_hz = args.physics_hz or PHYSICS_HZ
    per_skill = args.per_skill or DEFAULT_PER_SKILL
    n = len(skills) * per_skill
    t0 = time.perf_counter()
    bag = _bag(args) if args.bag else None
    try:
        with tqdm(total=n, unit='demo', disable=args.quiet, desc='simulating') as bar:
            interactions = generate(
                skills,
                per_skill,
                args.seed,
                args.jobs,
                physics_hz,
                progress=bar.update,
                rate_hz=args.rate,
                on_stream=bag.add if bag else None,
            )
    finally:
        if bag:
            bag.close()
    attrs = {
        'generator': 'kroco simulate',
        'seed': args.seed,
        'per_skill': per_skill,
        'skills': ' '.join(skills),
        'physics_hz': physics_hz,
        'sensor_rate_hz': args.rate,
    }
    try:
        write_dataset(
            args.output, interactions, attrs, dtype=np.float64 if args.float64 else np.float32
        )
    except OSError as e:
        raise CliError(f'{args.output}: cannot write ({e.strerror or e})') from None
    if not args.quiet:
        print(
            f'wrote {args.output}: {len(interactions)} demonstrations of {len(skills)} skills '
            f'in {time.perf_counter() - t0:.0f} s'
        )
    return 0


class _BagStream:
    """Demonstrations written back to back into one bag, on one simulated clock."""

    def __init__(self, path: str, rate_hz: float):
        from ..bags.stream_bag import StreamBag
        from ..sim.robot import JOINT_NAMES

        self.bag = StreamBag(path, rate_hz, list(JOINT_NAMES))
        self.t0 = 0.0
        self.dt = 1.0 / rate_hz

    def add(self, interaction, s: dict) -> None:
        t = self.t0 + s['t']
        for k in range(len(t)):
            self.bag.write_sample(
                t[k],
                (s['position'][k], s['orientation'][k]),
                (s['force'][k], s['torque'][k]),
                (s['gripper_width'][k], s['grasp_status'][k]),
                (s['joint_position'][k], s['joint_velocity'][k], s['joint_effort'][k]),
            )
        a = s['annotation']
        self.bag.write_annotation(
            int(interaction.key),
            a.skill,
            self.t0 + a.start,
            self.t0 + a.end,
            a.tool,
            a.environment,
            stamp=t[-1],
        )
        self.t0 = t[-1]

    def close(self) -> None:
        self.bag.close()


def _bag(args: argparse.Namespace) -> _BagStream:
    from ..bags.errors import BagError

    try:
        return _BagStream(args.bag, args.rate)
    except BagError as e:
        raise CliError(str(e)) from None
