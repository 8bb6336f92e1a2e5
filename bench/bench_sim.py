"""Speed of the PyBullet teaching simulation (issue 3, item 10).

- simulated seconds per wall second on one core, per skill, at the dataset's 50 Hz
  sensing (physics 1 kHz, and 500 Hz for comparison);
- whether `TeachingSession` keeps real time at 1 kHz (the live driver's worst case):
  real-time factor, per-step wall time, and the pause when the next demonstration's
  scene is built;
- the time to generate the default dataset (`--full`: really generate it, on all cores;
  otherwise an estimate from the wall and CPU time of dataset demonstrations, which
  simulate only what is stored).

    .venv/bin/python bench/bench_sim.py [--full] [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
from machine import describe

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src'))

from kroco_ros.core.skills import SKILLS
from kroco_ros.sim.teaching import Demonstration, TeachingSession
from kroco_ros.sim.teaching.generate import DEFAULT_PER_SKILL, demo_specs, generate, simulate_one


def per_core(physics_hz: float, repeats: int) -> dict:
    sim = wall = setup = 0.0
    per_skill = {}
    for spec in demo_specs(SKILLS, repeats, seed=123):
        t0 = time.perf_counter()
        d = Demonstration(spec.skill, spec.demo_seed, rate_hz=50.0, physics_hz=physics_hz)
        t1 = time.perf_counter()
        while not d.finished:
            d.step()
        t2 = time.perf_counter()
        d.close()
        setup += t1 - t0
        wall += t2 - t0
        sim += d.plan.duration
        s, w = per_skill.get(spec.skill, (0.0, 0.0))
        per_skill[spec.skill] = (s + d.plan.duration, w + t2 - t0)
    return {
        'sim_s': sim,
        'wall_s': wall,
        'setup_s': setup,
        'n': repeats * len(SKILLS),
        'per_skill': {k: s / w for k, (s, w) in per_skill.items()},
    }


def dataset_cost(repeats: int) -> dict:
    """Wall and CPU seconds per dataset demonstration (trimmed, as `kroco simulate`)."""
    wall = cpu = 0.0
    specs = demo_specs(SKILLS, repeats, seed=123)
    for spec in specs:
        t0, c0 = time.perf_counter(), time.process_time()
        simulate_one(spec)
        wall += time.perf_counter() - t0
        cpu += time.process_time() - c0
    return {'n': len(specs), 'wall_s': wall / len(specs), 'cpu_s': cpu / len(specs)}


def realtime_1khz(skills=SKILLS) -> dict:
    s = TeachingSession(skills=list(skills), rate_hz=1000.0, seed=5)
    steps = []
    t_start = time.perf_counter()
    last = t_start
    while not s.done:
        s.step()
        now = time.perf_counter()
        steps.append(now - last)
        last = now
    wall = last - t_start
    steps = np.array(steps)
    n = len(steps)
    # A driver paced at 1 kHz (sleeps when ahead, runs on when late): how far behind
    # real time does it ever fall?
    lag = worst_lag = 0.0
    for dt in steps:
        lag = max(0.0, lag + dt - 1e-3)
        worst_lag = max(worst_lag, lag)
    return {
        'samples': n,
        'sim_s': n / 1000.0,
        'wall_s': wall,
        'factor': n / 1000.0 / wall,
        'step_ms_median': 1e3 * float(np.median(steps)),
        'step_ms_p99': 1e3 * float(np.percentile(steps, 99)),
        'rebuild_ms_max': 1e3 * float(steps.max()),
        'late_frac': float(np.mean(steps > 1e-3)),
        'worst_lag_ms': 1e3 * worst_lag,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--full', action='store_true', help='really generate the default dataset')
    ap.add_argument('--repeats', type=int, default=2, help='demonstrations per skill per rate')
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    print(f'machine: {describe()} at start')
    for hz in (1000.0, 500.0):
        r = per_core(hz, args.repeats)
        print(
            f'physics {hz:.0f} Hz, sensing 50 Hz, 1 core: {r["sim_s"] / r["wall_s"]:.2f} simulated s '
            f'per wall s ({r["n"]} demonstrations, {r["sim_s"]:.0f} simulated s; scene set-up '
            f'{1e3 * r["setup_s"] / r["n"]:.0f} ms each)'
        )
        print('  per skill: ' + ', '.join(f'{k} {v:.1f}' for k, v in r['per_skill'].items()))
    c = dataset_cost(args.repeats)
    n = DEFAULT_PER_SKILL * len(SKILLS)
    print(
        f'dataset demonstration (only what is stored is simulated): {c["wall_s"]:.2f} s wall, '
        f'{c["cpu_s"]:.2f} s CPU each ({c["n"]} demonstrations); default dataset ({n}) on '
        f'{cores} otherwise idle cores: about {c["cpu_s"] * n / cores / 60:.1f} min'
    )
    rt = realtime_1khz()
    print(
        f'TeachingSession at 1 kHz (all eight skills, sensing every sample): '
        f'{rt["factor"]:.2f} x real time over {rt["sim_s"]:.0f} simulated s; step median '
        f'{rt["step_ms_median"]:.2f} ms, p99 {rt["step_ms_p99"]:.2f} ms; scene rebuild between '
        f'demonstrations up to {rt["rebuild_ms_max"]:.0f} ms; a paced 1 kHz driver falls behind by '
        f'at most {rt["worst_lag_ms"]:.0f} ms there and catches up'
    )
    if args.full:
        t0 = time.perf_counter()
        its = generate(SKILLS, DEFAULT_PER_SKILL, seed=0, jobs=cores)
        el = time.perf_counter() - t0
        print(
            f'default dataset generated: {len(its)} demonstrations in {el / 60:.1f} min on '
            f'{cores} cores'
        )
    return 0


if __name__ == '__main__':
    sys.exit(main())
