"""The force policy live against in-process, from the same starts (issue 24 item 7).

    .venv/bin/python bench/bench_policy_live.py [--per-start 3] [--starts N] [--repeats 1]

Trains a policy on the scripted teacher's demonstrations (as `kroco policy train` does),
then from each trained start runs it in-process (`sim/ballbox/runs.run`, the controller
called on every sample) and live: `kroco launch --policy` with the driver, kroco-policy
and kroco-conditioner as separate processes, the driver in real time. Prints, per start,
the time to get the ball out both ways (the driver's log says the live one) and the
live / in-process ratio; goal: live within 20 % of in-process.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'bench'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', '71')

from machine import describe  # noqa: E402

from kroco_ros.sim.ballbox import evaluation as pe  # noqa: E402
from kroco_ros.sim.ballbox.runs import run  # noqa: E402
from kroco_ros.sim.ballbox.spec import load_spec  # noqa: E402

KROCO = str(Path(sys.executable).with_name('kroco'))
OUT = re.compile(r'the ball is out of the box after ([0-9.]+) s')


def live(policy: Path, start, seed: int) -> float:
    """Seconds to get the ball out in the live graph (nan if it did not)."""
    args = [KROCO, 'launch', '--policy', str(policy), '--ball-start', *map(str, start)]
    args += ['--seed', str(seed), '--max-restarts', '0']
    p = subprocess.run(args, capture_output=True, text=True, timeout=240)
    m = OUT.search(p.stdout + p.stderr)
    return float(m.group(1)) if m else float('nan')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--per-start', type=int, default=3)
    ap.add_argument('--starts', type=int, default=0, help='the first N trained starts (0: all)')
    ap.add_argument('--repeats', type=int, default=1)
    args = ap.parse_args()
    spec = load_spec()
    policy = pe.train_policy(spec, pe.teach(spec, per_start=args.per_start))
    starts = list(spec.trained_starts)[: args.starts or None]
    print(f'bench_policy_live: {len(starts)} starts x {args.repeats}; {describe()}')
    ratios = []
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / 'policy.npz'
        policy.save(path)
        for st in starts:
            for rep in range(args.repeats):
                seed = 11 + rep
                r = run(spec, spec.start_xy(st), pe.PolicyController(policy), seed=seed)
                inproc = r.time_out
                t_live = live(path, st, seed)
                ratio = t_live / inproc if inproc and np.isfinite(t_live) else float('nan')
                ratios.append(ratio)
                print(
                    f'  start {st}: in-process {inproc:.2f} s, live {t_live:.2f} s, '
                    f'ratio {ratio:.2f}',
                    flush=True,
                )
    r = np.array(ratios)
    ok = np.isfinite(r)
    print(
        f'live / in-process: median {np.nanmedian(r):.2f}, max {np.nanmax(r):.2f}; '
        f'{int(ok.sum())} of {len(r)} live runs got the ball out; within 20 %: '
        f'{int(np.sum(r[ok] <= 1.2))} of {len(r)}; {describe()}'
    )


if __name__ == '__main__':
    main()
