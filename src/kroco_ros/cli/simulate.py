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
    parser.add_argument('--skills', nargs='+', default=list(SKILLS), metavar='SKILL',
                        help=f'skills to demonstrate (default: all eight: {" ".join(SKILLS)})')
    parser.add_argument('--per-skill', type=int, default=50, metavar='N',
                        help='demonstrations per skill (default: 50)')
    parser.add_argument('--seed', type=int, default=0, help='random seed (default: 0)')
    parser.add_argument('--jobs', type=int, default=None, metavar='J',
                        help='worker processes (default: one per core)')
    parser.add_argument('--rate', type=float, default=50.0, metavar='HZ',
                        help='sensor sample rate, 50-1000 Hz (default: 50, the dataset\'s own; '
                             'higher rates are box-filtered down to 50 Hz)')
    parser.add_argument('--physics-hz', type=float, default=None, metavar='HZ',
                        help='physics rate (default: 1000; 500 is cheaper and stable too)')
    parser.add_argument('--float64', action='store_true',
                        help='store float64 (default: float32, half the size)')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')


def _check(args: argparse.Namespace) -> list[str]:
    from ..core.skills import UnknownSkillError, skill_id

    try:
        skills = list(dict.fromkeys(skill_id(s) for s in args.skills))
    except UnknownSkillError as e:
        raise CliError(str(e)) from None
    if args.per_skill < 1:
        raise CliError(f'--per-skill must be at least 1, got {args.per_skill}')
    if args.jobs is not None and args.jobs < 1:
        raise CliError(f'--jobs must be at least 1, got {args.jobs}')
    if not 50.0 <= args.rate <= 1000.0:
        raise CliError(f'--rate must be within 50 and 1000 Hz, got {args.rate:g}')
    if args.physics_hz is not None and not 200.0 <= args.physics_hz <= 4000.0:
        raise CliError(f'--physics-hz must be within 200 and 4000 Hz, got {args.physics_hz:g}')
    return skills


def run(args: argparse.Namespace) -> int:
    skills = _check(args)      # before the slow PyBullet import

    import time

    import numpy as np
    from tqdm import tqdm

    from ..core.dataset import write_dataset
    from ..sim.generate import generate
    from ..sim.session import PHYSICS_HZ

    physics_hz = args.physics_hz or PHYSICS_HZ
    n = len(skills) * args.per_skill
    t0 = time.perf_counter()
    with tqdm(total=n, unit='demo', disable=args.quiet, desc='simulating') as bar:
        interactions = generate(skills, args.per_skill, args.seed, args.jobs, physics_hz,
                                progress=bar.update, rate_hz=args.rate)
    attrs = {'generator': 'kroco simulate', 'seed': args.seed, 'per_skill': args.per_skill,
             'skills': ' '.join(skills), 'physics_hz': physics_hz, 'sensor_rate_hz': args.rate}
    try:
        write_dataset(args.output, interactions, attrs,
                      dtype=np.float64 if args.float64 else np.float32)
    except OSError as e:
        raise CliError(f'{args.output}: cannot write ({e.strerror or e})') from None
    if not args.quiet:
        print(f'wrote {args.output}: {len(interactions)} demonstrations of {len(skills)} skills '
              f'in {time.perf_counter() - t0:.0f} s')
    return 0
