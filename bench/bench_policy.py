"""Fig. 3- and Fig. 6-like measures of the force policy in the ball-in-box scene.

Teaches (scripted teacher, 3 demonstrations from each trained start), ranks the wrench
components by mutual information with the joint positions, trains the ergodic HMM, then
runs teacher, learned policy and random motion from the trained starts and from
`--random` untrained ones, in-process, faster than real time. Prints success, mean time,
policy/teacher time ratio and the trajectory MSE; writes the two figures.

    nice .venv/bin/python bench/bench_policy.py --random 50
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('--random', type=int, default=50)
    ap.add_argument('--cap', type=float, default=60.0)
    ap.add_argument('--states', type=int, default=4)
    ap.add_argument('--figures', default='docs/figures')
    a = ap.parse_args()
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from kroco_ros.core.policy import WRENCH_NAMES, rank_inputs
    from kroco_ros.sim import policy_eval as pe
    from kroco_ros.sim.ballbox import load_spec

    spec = load_spec()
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
        f'({sim_s / wall:.1f}x real time; 2-core shared Xeon)'
    )
    print(f'{"method":8s} {"starts":9s} {"success":>8s} {"mean time [s]":>14s}')
    means = {}
    for trained in (True, False):
        for m in ('teacher', 'policy', 'random'):
            sel = [o for o in res if o.method == m and o.trained == trained]
            ok = [o.time for o in sel if o.success]
            means[m, trained] = np.mean(ok) if ok else float('nan')
            print(
                f'{m:8s} {"trained" if trained else "untrained":9s} '
                f'{len(ok)}/{len(sel):<6d} {means[m, trained]:14.2f}'
            )
    for trained in (True, False):
        print(
            f'policy/teacher mean time ({"trained" if trained else "untrained"}): '
            f'{means["policy", trained] / means["teacher", trained]:.2f}'
        )
    mses = []
    for i in range(len(res) // 3):
        t, p = res[3 * i], res[3 * i + 1]
        mses.append(pe.trajectory_mse(t.run, p.run, spec.strategy_joints))
    print(
        f'joint trajectory MSE teacher vs policy (normalised time): median {np.median(mses):.4f} '
        f'rad^2, p90 {np.quantile(mses, 0.9):.4f}'
    )
    out = Path(a.figures)
    out.mkdir(parents=True, exist_ok=True)
    # Fig. 3: torques coloured by initial ball position.
    fig, ax = plt.subplots(figsize=(5, 4.5))
    cmap = plt.get_cmap('tab10')
    for k, c in enumerate(conditioned):
        i = k // 3
        ax.plot(
            c[:, 3],
            c[:, 4],
            '.',
            ms=2,
            color=cmap(i % 10),
            label=str(spec.trained_starts[i]) if k % 3 == 0 else None,
        )
    ax.set_xlabel('torque x [Nm]')
    ax.set_ylabel('torque y [Nm]')
    ax.set_title('Conditioned wrist torques, by initial ball position')
    ax.legend(fontsize=6, markerscale=4, title='start (fraction)', title_fontsize=6)
    fig.tight_layout()
    fig.savefig(out / 'policy_torques.png', dpi=110)
    # Fig. 6: mean time per trained start, for the three methods.
    fig, ax = plt.subplots(figsize=(7, 3.5))
    w = 0.27
    for j, m in enumerate(('teacher', 'policy', 'random')):
        ts = [o.time if o.success else np.nan for o in res if o.method == m and o.trained]
        ax.bar(np.arange(len(ts)) + (j - 1) * w, ts, w, label=m)
    ax.set_xticks(range(len(spec.trained_starts)))
    ax.set_xticklabels([str(s) for s in spec.trained_starts], fontsize=6)
    ax.set_ylabel('time to get the ball out [s]')
    ax.set_xlabel('trained initial ball position (fraction of the free half-width)')
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / 'policy_times.png', dpi=110)


if __name__ == '__main__':
    main()
