"""The force policy live against in-process, from the same starts (issue 24 item 7).

    .venv/bin/python bench/bench_policy_live.py [--per-start 3] [--starts N] [--repeats 1]
        [--baseline-src OLD/src]

Trains a policy on the scripted teacher's demonstrations (as `kroco policy train` does),
then from each trained start runs it in-process (`sim/ballbox/runs.run`, the controller
called on every sample) and live: `kroco launch --policy` with the driver, kroco-policy
and kroco-conditioner as separate processes, the driver in real time. Prints, per start,
the time to get the ball out both ways (the driver's log says the live one) and the
live / in-process ratio; goal: live within 20 % of in-process. With `--baseline-src` (the
`src/` of another checkout, e.g. `git archive main src | tar -x -C /tmp/old`) every live
run is made twice, the other code first and then this one, so that both see the same
machine (its speed varies 2x from day to day). The nodes' reports say where the time went:
the driver's steps executed with the answer to the sample before them (or an older
command) and its latency from a sample to the first command after it, the policy's
samples missing between stamps and how long after its stamp a wrench was answered.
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


REPORTS = (
    re.compile(
        r'(\d+ steps executed a command sent after the sample before them, \d+ an older one)'
    ),
    re.compile(r'first command after a sample: ([^(]*)'),
    re.compile(r'(\d+ samples missing between their stamps)'),
    re.compile(r'command after its wrench stamp: ([^(]*)'),
    re.compile(r'(behind real time at most \d+ ms)'),
    re.compile(r'(no wrench for [0-9.]+ s)'),
)


def live(
    policy: Path, start, seed: int, src: str | None = None, hole_wall: int | None = None
) -> tuple[float, str]:
    """Seconds to get the ball out in the live graph (nan if it did not), and what the
    nodes' reports say of the commands' timing; `src`: the code to run (PYTHONPATH)."""
    args = [KROCO, 'launch', '--policy', str(policy), '--ball-start', *map(str, start)]
    args += ['--seed', str(seed), '--max-restarts', '0']
    if hole_wall is not None:
        args += ['--hole-wall', str(hole_wall)]
    env = dict(os.environ, **({'PYTHONPATH': src} if src else {}))
    p = subprocess.run(args, capture_output=True, text=True, timeout=240, env=env)
    text = p.stdout + p.stderr
    m = OUT.search(text)
    found = [r.search(text) for r in REPORTS]
    said = '; '.join(f.group(1).strip().rstrip(',') for f in found if f)
    return (float(m.group(1)) if m else float('nan')), said


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--per-start', type=int, default=3)
    ap.add_argument('--starts', type=int, default=0, help='the first N trained starts (0: all)')
    ap.add_argument('--repeats', type=int, default=1)
    ap.add_argument('--baseline-src', help="another checkout's src/: its live runs beside these")
    ap.add_argument(
        '--task',
        choices=('corner', 'walls'),
        default='corner',
        help="walls: the felt-wrench teacher's 16-state policy (bench_policy_walls.py) in "
        '--scenes untrained scenes; the code before issue 24 item 7 cannot run it live',
    )
    ap.add_argument('--scenes', type=int, default=4, help='--task walls: untrained scenes')
    args = ap.parse_args()
    spec = load_spec()
    cases = _walls_cases(spec, args) if args.task == 'walls' else _corner_cases(spec, args)
    print(f'bench_policy_live: task {args.task}, {len(cases)} cases x {args.repeats}; {describe()}')
    codes = [('baseline', args.baseline_src)] if args.baseline_src and args.task == 'corner' else []
    codes.append(('this code', None))
    ratios: dict[str, list[float]] = {name: [] for name, _ in codes}
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / 'policy.npz'
        cases[0][3].save(path)
        for label, start, hole_wall, _, in_process in cases:
            for rep in range(args.repeats):
                seed = 11 + rep
                inproc = in_process(seed)
                for name, src in codes:
                    t_live, said = live(path, start, seed, src, hole_wall)
                    ok = inproc and np.isfinite(t_live)
                    ratio = t_live / inproc if ok else float('nan')
                    ratios[name].append(ratio)
                    print(
                        f'  {label} seed {seed}: in-process {inproc:.2f} s, live ({name}) '
                        f'{t_live:.2f} s, ratio {ratio:.2f}; load {os.getloadavg()[0]:.1f}\n'
                        f'    {said}',
                        flush=True,
                    )
    for name, values in ratios.items():
        r = np.array(values)
        ok = np.isfinite(r)
        print(
            f'{name}: live / in-process median {np.nanmedian(r):.2f}, max {np.nanmax(r):.2f}; '
            f'{int(ok.sum())} of {len(r)} live runs got the ball out; within 20 %: '
            f'{int(np.sum(r[ok] <= 1.2))} of {len(r)}'
        )
    print(describe())


def _corner_cases(spec, args) -> list:
    """(label, start, hole wall, policy, in-process run(seed) -> time) per trained start."""
    policy = pe.train_policy(spec, pe.teach(spec, per_start=args.per_start))

    def case(st):
        def in_process(seed: int) -> float:
            return run(spec, spec.start_xy(st), pe.PolicyController(policy), seed=seed).time_out

        return (f'start {st}', st, None, policy, in_process)

    return [case(st) for st in list(spec.trained_starts)[: args.starts or None]]


def _walls_cases(spec, args) -> list:
    """The same for the walls task: its policy as bench_policy_walls.py trains it, and
    untrained scenes (the hole's wall, the ball's start as box-frame fractions)."""
    from kroco_ros.sim.ballbox import trials as tr
    from kroco_ros.sim.ballbox import walls

    demos = [r for r in tr.teach(spec, per_scene=args.per_start) if r.success]
    policy = tr.train(spec, demos, n_states=16)
    policy.meta['task'] = 'walls'
    cases = []
    for sc in walls.scene_starts(args.scenes, np.random.default_rng([3, 11])):
        s = tr.noisy(spec, sc, None)
        start = [float(v) for v in walls.start_xy(s, sc[1], sc[2]) / s.free_half]

        def in_process(seed: int, s=s, sc=sc) -> float:
            return tr.scene_run(s, sc, pe.PolicyController(policy), seed).time_out

        cases.append(
            (f'wall {sc[0]} start {np.round(start, 2).tolist()}', start, sc[0], policy, in_process)
        )
    return cases


if __name__ == '__main__':
    main()
