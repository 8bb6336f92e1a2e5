"""Fig. 3- and Fig. 6-like measures of the force policy in the ball-in-box scene's
`corner` task (the paper's box). The evaluation's default task, where the forces are
needed, is `walls`: bench/bench_policy_walls.py (docs/policy.md).

Teaches (scripted teacher, 3 demonstrations from each trained start), ranks the wrench
components by mutual information with the joint positions, trains the ergodic HMM, then
runs teacher, learned policy and random motion from the trained starts and from
`--random` untrained ones, in-process, faster than real time. Prints success, mean time,
policy/teacher time ratio and the trajectory MSE; writes the figures (Fig. 3-, 4-, 5- and 6-like).

    nice .venv/bin/python bench/bench_policy.py --random 50
    nice .venv/bin/python bench/bench_policy.py --random 10 --box 0.4 0.4 --figures ''
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
from machine import describe


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('--random', type=int, default=50)
    ap.add_argument('--cap', type=float, default=60.0)
    ap.add_argument('--states', type=int, default=4)
    ap.add_argument('--figures', default='docs/images', help="'' writes none")
    ap.add_argument(
        '--box',
        type=float,
        nargs=2,
        metavar=('L', 'W'),
        help="the box's inner length and width [m] instead of the scene's (all else kept)",
    )
    a = ap.parse_args()

    from kroco_ros.core.policy.ranking import WRENCH_NAMES, rank_inputs
    from kroco_ros.sim.ballbox import evaluation as pe
    from kroco_ros.sim.ballbox.spec import load_spec

    spec = load_spec()
    if a.box:
        spec = dataclasses.replace(spec, inner=(a.box[0], a.box[1], spec.inner[2]))
        print(f'box {a.box[0]:g} x {a.box[1]:g} m inside (scene: 0.2 x 0.2), all else the same')
    t0 = time.perf_counter()
    runs = pe.teach(spec, per_start=3)
    cond = pe.conditioning_of(spec)
    conditioned = [cond.apply(pe.as_demonstration(r)) for r in runs]
    mi = rank_inputs(np.concatenate(conditioned), np.concatenate([r.joint_position for r in runs]))
    print(f'{len(runs)} demonstrations in {time.perf_counter() - t0:.1f} s')
    print('MI with the joint positions (mean over moving joints), nats:')
    for n, v in sorted(zip(WRENCH_NAMES, mi), key=lambda x: -x[1]):
        print(f'  {n:9s} {v:.3f}')
    t1 = time.perf_counter()
    policy = pe.train_policy(spec, runs, n_states=a.states)
    print(f'trained {a.states}-state HMM in {time.perf_counter() - t1:.1f} s: {policy.meta}')
    t2 = time.perf_counter()
    res = pe.evaluate(spec, policy, n_random=a.random, time_cap=a.cap)
    wall = time.perf_counter() - t2
    sim_s = sum(o.run.t[-1] for o in res)
    print(
        f'evaluation: {len(res)} runs, {sim_s:.0f} s simulated in {wall:.0f} s '
        f'({sim_s / wall:.1f}x real time; {describe()})'
    )
    for line in pe.report(res, spec):
        print(line)
    if not a.figures:
        return
    out = Path(a.figures)
    out.mkdir(parents=True, exist_ok=True)
    labels = [pe.start_label(r.start, spec) for r in runs]
    pe.plot_torques(conditioned, labels, out / 'policy_torques.png')
    pe.plot_times(res, spec, out / 'policy_times.png')
    pe.plot_reproduction(res, spec, out / 'policy_reproduction.png')
    pe.plot_states(policy, [pe.as_demonstration(r) for r in runs], out / 'policy_states.png')


if __name__ == '__main__':
    main()
