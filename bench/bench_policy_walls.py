"""The force policy on the task that needs the forces (issue 24 items 1-3, docs/policy.md):
the `walls` ball-in-box task, the hole in the middle of one of the four walls (which one
varies per scene), the floor a ramp down to it.

Teaches (the felt-wrench teacher, `--per-scene` demonstrations in each of the 16 trained
scenes), trains the policy, searches the best fixed open-loop tilt sequence on the trained
scenes only, then runs every method `--trials` times in each of `--scenes` untrained
scenes (noise in the ball's mass and friction, the sensor's bias and noise): the teacher,
the policy, the open-loop sequence, the policy with zeros for its force input, the policy
fed another scene's recording, random motion. Prints the table (success within the cap
and within 1x, 1.5x, 2x the teacher's median time in the same scene, time quantiles,
path length), the goals, the machine line; writes docs/images/policy_walls_*.png.

    nice -n 5 .venv/bin/python bench/bench_policy_walls.py --scenes 20 --trials 5
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from machine import describe
from plots import pyplot


def _trial(job):
    from kroco_ros.sim.ballbox import trials as tr

    return tr.one_trial(*job)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('--scenes', type=int, default=20, help='untrained scenes')
    ap.add_argument('--trials', type=int, default=5, help='per scene and method')
    ap.add_argument('--per-scene', type=int, default=3, help='demonstrations per trained scene')
    ap.add_argument('--states', type=int, default=16)
    ap.add_argument('--search', type=int, nargs=2, default=(40, 30), metavar=('RANDOM', 'LOCAL'))
    ap.add_argument('--cap', type=float, default=4.0, help='[s] a run ends unsolved after it')
    ap.add_argument('--jobs', type=int, default=1)
    ap.add_argument('--seed', type=int, default=3)
    ap.add_argument('--figures', default='docs/images', help="'' writes none")
    a = ap.parse_args()

    from kroco_ros.sim.ballbox import trials as tr
    from kroco_ros.sim.ballbox import walls
    from kroco_ros.sim.ballbox.spec import load_spec

    spec = load_spec()
    print(describe())
    t0 = time.perf_counter()
    runs = tr.teach(spec, per_scene=a.per_scene)
    n_tr = len(walls.TRAINED)
    t_teach = {  # the teacher's median time in each trained scene, for the open-loop search
        i: float(np.nanmedian([r.time_out for r in runs[i * a.per_scene : (i + 1) * a.per_scene]]))
        for i in range(n_tr)
    }
    demos = [r for r in runs if r.success]  # a failed demonstration is not taught from
    print(
        f'{len(runs)} demonstrations, {len(demos)} out, median '
        f'{np.median([r.time_out for r in demos]):.2f} s ({time.perf_counter() - t0:.0f} s)'
    )
    t1 = time.perf_counter()
    policy = tr.train(spec, demos, n_states=a.states)
    print(f'trained {a.states}-state HMM on {policy.inputs} ({time.perf_counter() - t1:.0f} s)')
    t2 = time.perf_counter()
    open_loop, (hits, mean_t) = tr.search_open_loop(spec, t_teach, *a.search, seed=a.seed)
    print(
        f'open-loop search ({sum(a.search)} sequences on the {n_tr} trained scenes, '
        f'{time.perf_counter() - t2:.0f} s): best {hits}/{n_tr} within 1.5x the teacher, '
        f'mean {mean_t:.2f} s; waypoints (q6, q7 tilt [rad], hold [s]): '
        + ', '.join(f'({w[0]:+.2f}, {w[1]:+.2f}, {w[2]:.2f})' for w in open_loop)
    )
    scenes = walls.scene_starts(a.scenes, np.random.default_rng([a.seed, 11]))
    recordings = tr.recordings(spec, policy, scenes, a.seed)
    jobs = [
        (spec, scenes, m, i, k, policy, open_loop, recordings, a.cap, a.seed)
        for m in tr.METHODS
        for i in range(len(scenes))
        for k in range(a.trials)
    ]
    t3 = time.perf_counter()
    if a.jobs > 1:
        with ProcessPoolExecutor(a.jobs) as ex:
            results = list(ex.map(_trial, jobs, chunksize=4))
    else:
        results = [_trial(j) for j in jobs]
    wall = time.perf_counter() - t3
    sim_s = sum(t.sim_time for t in results)
    print(
        f'{len(results)} runs ({a.scenes} untrained scenes x {a.trials} trials x '
        f'{len(tr.METHODS)} methods), {sim_s:.0f} s simulated in {wall:.0f} s; {describe()}'
    )
    rows = tr.summary(results)
    for line in tr.report_lines(rows):
        print(line)
    if a.figures:
        out = Path(a.figures)
        out.mkdir(parents=True, exist_ok=True)
        plot(results, rows, scenes, out / 'policy_walls.png')


def plot(results, rows, scenes, path) -> None:
    """Fig. 6 with spread: success within 1x/1.5x/2x the teacher's time per method; each
    method's times relative to the teacher's median in the same scene; path lengths;
    and per scene, the time of every trial of teacher, policy and open-loop."""
    from kroco_ros.sim.ballbox import trials as tr

    plt = pyplot()
    methods = [r['method'] for r in rows]
    t_med = {}
    for i in range(len(scenes)):
        ok = [t.time for t in results if t.method == 'teacher' and t.scene == i and t.success]
        t_med[i] = float(np.median(ok)) if ok else np.nan
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    ax = axes[0, 0]
    x = np.arange(len(methods))
    for j, f in enumerate((1.0, 1.5, 2.0)):
        ax.bar(x + (j - 1) * 0.27, [100 * r[f'within_{f:g}x'] for r in rows], 0.27,
               label=f'within {f:g}x the teacher')  # fmt: skip
    ax.axhline(95, color='k', lw=0.8, ls='--')
    ax.axhline(50, color='0.5', lw=0.8, ls=':')
    ax.set_xticks(x, [tr.LABELS[m] for m in methods], rotation=20, ha='right', fontsize=7)
    ax.set_ylabel('trials out [%]')
    ax.legend(fontsize=7)
    ax.set_title("success (dashed: the policy's goal, dotted: the baselines' bound)", fontsize=8)
    ax = axes[0, 1]
    rel = [
        [t.time / t_med[t.scene] if t.success else 4.0 for t in results if t.method == m]
        for m in methods
    ]
    ax.boxplot(rel, whis=(5, 95))
    ax.set_xticks(x + 1, [tr.LABELS[m] for m in methods], rotation=20, ha='right', fontsize=7)
    ax.set_ylim(0, 4.2)
    ax.set_ylabel("time / teacher's median in the scene (4: not out)")
    ax.set_title('time distributions (box: quartiles, whiskers: 5-95 %)', fontsize=8)
    ax = axes[1, 0]
    ax.boxplot([[t.path for t in results if t.method == m] for m in methods], whis=(5, 95))
    ax.set_xticks(x + 1, [tr.LABELS[m] for m in methods], rotation=20, ha='right', fontsize=7)
    ax.set_ylabel('strategy-joint path until out [rad]')
    ax.set_title('path length', fontsize=8)
    ax = axes[1, 1]
    for j, (m, c) in enumerate((('teacher', 'C0'), ('policy', 'C1'), ('open-loop', 'C2'))):
        for i in range(len(scenes)):
            ts = [t.time for t in results if t.method == m and t.scene == i and t.success]
            nf = sum(1 for t in results if t.method == m and t.scene == i and not t.success)
            xs = np.full(len(ts), i + (j - 1) * 0.25)
            ax.plot(xs, ts, '.', color=c, ms=4, label=tr.LABELS[m] if i == 0 else None)
            if nf:
                ax.plot([i + (j - 1) * 0.25], [0.05], 'x', color=c, ms=5)
    ax.set_xlabel('untrained scene (x at the bottom: trials not out)')
    ax.set_ylabel('time to get the ball out [s]')
    ax.legend(fontsize=7)
    ax.set_title('per scene, every trial', fontsize=8)
    fig.suptitle(
        'Ball in box, hole in an unknown wall (walls task): Fig. 6 with spread', fontsize=10
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f'wrote {path}')


if __name__ == '__main__':
    main()
