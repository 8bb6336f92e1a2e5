"""Per skill: how often the executor does a taught skill on a scene changed from where it
was taught, beside replaying the taught trajectory in position control (the baseline),
with both peak forces (docs/execution.md "Measured").

    PYTHONPATH=src python bench/bench_execute.py [--scenes N] [--skills press,touch]

Each scene: the simulated teacher demonstrates the skill in the commanded scene drawn
from seed k (sim/teaching/execute.py `teach`), its window becomes an instance and a
program; then the environment is moved (up to 5 cm, in the table's plane for a loose
box), turned about the vertical (up to 15 degrees) and re-materialed, and the program is
executed there and the taught poses replayed there. One criterion per skill, the same
for both (measured from the run's samples and, for a push, the box):
- press: the force along the taught normal within 10 % of the taught level for a stretch
  of at least 0.8 x the taught hold;
- touch: the peak force against the approach within 1 N of the taught threshold;
- press_and_slide: while sliding (in contact, moving along the taught direction faster
  than 5 mm/s), 90 % of the samples within 20 % of the taught normal force, and at
  least 90 % of the taught distance slid;
- push: the box moved by the taught distance, within 1 cm, along the taught direction.
The forces are tared over the first 0.1 s of the run (the tool in free space).
Friction: every environment body's coefficient (Bullet multiplies the two bodies' at a
contact: a box on the table 0.55^2..0.8^2 = 0.3..0.64, taught with 0.4..0.6); stiffness:
the press's pad or block, log-uniform 2e4..2e5 N/m on every other scene.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from execute_criteria import judge, person_for, replay_person
from machine import describe

from kroco_ros.core.execution import ExecutionLimits
from kroco_ros.sim.teaching.execute import (
    RATE_HZ,
    SceneChange,
    replay,
    run_program,
    teach,
)

#: skill -> (environments taught on, the object rests on the table: moved in its plane)
SCENES = {
    'press': (('block', 'foam_pad'), False),
    'touch': (('block',), False),
    'press_and_slide': (('surface_wood', 'surface_rubber'), False),
    'push': (('loose_box',), True),
    'insert': (('peg_hole',), False),
    'contour': (('box_edges',), True),
    'turn': (('valve',), True),
    'hand_over': (('person',), False),
}
NEW = ('insert', 'contour', 'turn', 'hand_over')  # judged by execute_criteria.py
#: skill -> the tool it is taught and executed with (else the bare gripper)
TOOLS = {'insert': 'cylinder', 'contour': 'cylinder', 'hand_over': 'cylinder'}


def _longest(mask: np.ndarray) -> int:
    best = run = 0
    for v in mask:
        run = run + 1 if v else 0
        best = max(best, run)
    return best


def success(skill: str, inst, run) -> bool:
    if len(run.force) < 50:
        return False
    # The force tared as the executor tares it: over the first 0.1 s, in free space.
    f, p = run.force - run.force[:25].mean(axis=0), run.position
    if skill == 'press':
        fn = f @ inst.contact_normal
        ok = np.abs(fn - inst.force) <= 0.1 * inst.force
        return _longest(ok) >= 0.8 * inst.hold_s * RATE_HZ
    if skill == 'touch':
        d = inst.motion_direction if inst.motion_direction.any() else -inst.contact_normal
        return abs(float(np.max(-(f @ d))) - inst.threshold) <= 1.0
    if skill == 'press_and_slide':
        fn = f @ inst.contact_normal
        v = np.gradient(p @ inst.motion_direction) * RATE_HZ
        sliding = (fn > 0.5 * inst.force) & (v > 0.005)
        if sliding.sum() < 10:
            return False
        within = np.abs(fn[sliding] - inst.force) <= 0.2 * inst.force
        slid = float(np.sum(v[sliding])) / RATE_HZ
        return within.mean() >= 0.9 and slid >= 0.9 * inst.distance
    if skill == 'push':
        moved = float(run.moved['box'] @ inst.motion_direction)
        return abs(moved - inst.distance) <= 0.01
    raise ValueError(skill)


def change_for(skill: str, k: int, on_table: bool) -> SceneChange:
    rng = np.random.default_rng(10_000 + k)
    c = SceneChange.random(rng, vertical=not on_table)
    if skill == 'press' and k % 2:
        c = SceneChange(
            c.offset, c.yaw_deg, stiffness=float(np.exp(rng.uniform(*np.log([2e4, 2e5]))))
        )
    elif skill == 'press_and_slide':
        c = SceneChange(c.offset, c.yaw_deg, friction=float(rng.uniform(0.25, 0.9)))
    elif skill == 'push':
        c = SceneChange(c.offset, c.yaw_deg, friction=float(rng.uniform(0.55, 0.8)))
    elif skill == 'contour':
        c = SceneChange(c.offset, c.yaw_deg, friction=float(rng.uniform(0.2, 0.5)))
    elif skill == 'hand_over':
        c = SceneChange()  # nothing to move: the person differs (execute_criteria.person_for)
    return c


def _along(inst, run) -> tuple[np.ndarray, np.ndarray]:
    """Time from the first contact and the tared force against the approach (a touch:
    its approach; a hand-over: the person's pull; a turn: the force's magnitude)."""
    f = run.force - run.force[:25].mean(axis=0)
    if inst.skill in ('touch', 'hand_over', 'insert'):
        d = inst.motion_direction
        f = (-1.0 if inst.skill != 'hand_over' else 1.0) * (f @ d)
    elif inst.contact_normal.any():
        f = f @ inst.contact_normal
    else:
        f = np.linalg.norm(f, axis=1)
    hit = np.flatnonzero(f > 2.0)
    t0 = run.t[hit[0]] if len(hit) else run.t[0]
    return run.t - t0, f


def plot(path: str, first: int = 0) -> None:
    """Per skill, its first scene: the taught force, the executed one on the changed
    scene, the replay."""
    from plots import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(4, 2, figsize=(10, 12))
    for ax, skill in zip(axes.flat, SCENES, strict=True):
        envs, on_table = SCENES[skill]
        tool = TOOLS.get(skill, 'gripper')
        k = first
        inst, samples, program = teach(skill, envs[0], tool, seed=k)
        change = change_for(skill, k, on_table)
        person, _ = person_for(k, inst) if skill == 'hand_over' else (None, True)
        run = run_program(program, envs[0], tool, change, seed=k, person=person)
        rp = replay_person(person) if person is not None else None
        base = replay(samples, envs[0], tool, change, seed=k, person=rp)
        taught = replace(run, t=samples.t, force=samples.force)
        for r, style, label in (
            (taught, 'k-', 'taught'),
            (run, 'b-', f'executed ({run.runner.outcome})'),
            (base, 'r--', 'replayed poses'),
        ):
            t, f = _along(inst, r)
            ax.plot(t, f, style, lw=1, label=label)
        ax.set_xlim(-1.0, 30.0 if skill in ('insert', 'contour') else 10.0)
        ax.set_title(f'{skill} on {envs[0]} (scene {k}):\n{change.describe()}', fontsize=8)
        ax.set_xlabel('time from the first contact [s]')
        ax.set_ylabel('force [N]')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc='upper right')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    print(f'wrote {path}')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--scenes', type=int, default=10)
    ap.add_argument('--skills', default=','.join(SCENES))
    ap.add_argument('--plot', metavar='PNG', help='only the figure of scene 0 per skill')
    ap.add_argument(
        '--first',
        type=int,
        default=0,
        help='the first scene number (the scene seeds): develop on one, report on another',
    )
    args = ap.parse_args()
    if args.plot:
        plot(args.plot, args.first)
        return 0
    print(describe())
    limit = ExecutionLimits().max_force_n
    rows = []
    t_start = time.time()
    for skill in args.skills.split(','):
        envs, on_table = SCENES[skill]
        ex_ok = base_ok = 0
        ex_peak, base_peak, fails = [], [], []
        tool = TOOLS.get(skill, 'gripper')
        for k in range(args.first, args.first + args.scenes):
            env = envs[k % len(envs)]
            inst, samples, program = teach(skill, env, tool, seed=k)
            if inst.unknown:
                fails.append(f'scene {k}: taught window lacks {sorted(inst.unknown)}')
                continue
            change = change_for(skill, k, on_table)
            person, pulls = person_for(k, inst) if skill == 'hand_over' else (None, True)
            run = run_program(program, env, tool, change, seed=k, person=person)
            if skill in NEW:
                done = run.runner.outcome == 'done' or (skill == 'hand_over' and not pulls)
                ok = done and judge(skill, inst, run, samples, person, pulls)
            else:
                ok = run.runner.outcome == 'done' and success(skill, inst, run)
            ex_ok += ok
            if not ok:
                why = run.runner.reason or 'criterion not met'
                fails.append(f'scene {k} {env} ({change.describe()}): {why}')
            rp = replay_person(person) if person is not None else None
            base = replay(samples, env, tool, change, seed=k, person=rp)
            if skill in NEW:
                base_ok += judge(skill, inst, base, samples, rp, pulls, replayed=True)
            else:
                base_ok += success(skill, inst, base)
            ex_peak.append(run.peak_force)
            base_peak.append(base.peak_force)
        n = len(ex_peak)
        rows.append((skill, n, ex_ok, base_ok, ex_peak, base_peak))
        print(f'{skill}: executor {ex_ok}/{n}, baseline {base_ok}/{n}', flush=True)
        for f in fails[:10]:
            print(f'  {f}')
    print(f'\n{time.time() - t_start:.0f} s wall')
    print(
        '\n| skill | scenes | executor | baseline | executor peak force median / max [N] '
        f'| baseline peak force median / max [N] | baseline runs above {limit:g} N |'
    )
    print('|---|---|---|---|---|---|---|')
    for skill, n, e, b, ep, bp in rows:
        if not n:
            continue
        above = sum(p > limit for p in bp)
        print(
            f'| {skill} | {n} | {e / n:.0%} | {b / n:.0%} | {np.median(ep):.1f} / {max(ep):.1f} '
            f'| {np.median(bp):.1f} / {max(bp):.1f} | {above} |'
        )
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
