"""How often each skill's needed parameters are read from the shipped dataset's windows,
and how close the readings are to what the scripted teacher planned where the dataset
records it (docs/skills.md, "Measured").

    PYTHONPATH=src python bench/bench_instances.py [DATASET.h5]

The dataset records the teacher's planned force (`target_force`: press level, slide and
contour normal force, insertion force, a dial's push, the hand-over pull; after the
style's force scale) and a turn's spindle friction (`friction_torque`). Turn angles, push
and insertion distances are held to the plan on simulated demonstrations in
tests/sim/test_instances_sim.py.
"""

from __future__ import annotations

import collections
import sys
from pathlib import Path

import numpy as np

from kroco_ros.core.instances import NEEDS, extract
from kroco_ros.core.recognition.dataset import read_dataset
from kroco_ros.core.skills import SKILLS

SHIPPED = Path(__file__).resolve().parents[1] / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'
#: skill -> (parameter compared with target_force, what it is)
FORCE_PLAN = {
    'touch': 'threshold',
    'press': 'force',
    'press_and_slide': 'force',
    'contour': 'force',
    'insert': 'force',
    'hand_over': 'threshold',
    'turn': 'force',
}


def main(path: str) -> None:
    ds = read_dataset(path)
    read = collections.defaultdict(collections.Counter)
    n = collections.Counter()
    rel = collections.defaultdict(list)
    torque = collections.defaultdict(list)
    for it in ds.interactions:
        inst = extract(it.samples, it.skill, int(it.key))
        n[it.skill] += 1
        for p in NEEDS[it.skill]:
            read[it.skill][p] += p not in inst.unknown
        k = FORCE_PLAN.get(it.skill)
        plan = it.attrs.get('target_force')
        if k and plan and np.isfinite(getattr(inst, k)):
            rel[it.skill].append(getattr(inst, k) / plan - 1.0)
        if it.skill == 'turn' and np.isfinite(inst.torque) and it.attrs.get('friction_torque'):
            torque[it.environment].append(inst.torque / it.attrs['friction_torque'] - 1.0)
    print(f'{len(ds)} windows of {path}\n')
    print('| skill | windows | needed parameters read (of the windows) |')
    print('|---|---|---|')
    for s in SKILLS:
        cells = ', '.join(
            f'{p} {read[s][p]}' for p in NEEDS[s] if p not in ('duration_s', 'time_limit_s')
        )
        print(f'| {s} | {n[s]} | {cells} |')
    print('\n| skill | read vs plan | n | median | 10-90 % | within 10 % | within 15 % |')
    print('|---|---|---|---|---|---|---|')
    for s in SKILLS:
        r = np.array(rel.get(s, []))
        if len(r):
            lo, hi = np.quantile(r, [0.1, 0.9])
            print(
                f'| {s} | {FORCE_PLAN[s]} / target_force | {len(r)} | {np.median(r):+.1%} | '
                f'{lo:+.1%} .. {hi:+.1%} | {np.mean(np.abs(r) <= 0.10):.0%} | '
                f'{np.mean(np.abs(r) <= 0.15):.0%} |'
            )
    for env, r in sorted(torque.items()):
        r = np.array(r)
        print(
            f'| turn ({env}) | torque / friction_torque | {len(r)} | {np.median(r):+.1%} | '
            f'{np.quantile(r, 0.1):+.1%} .. {np.quantile(r, 0.9):+.1%} | '
            f'{np.mean(np.abs(r) <= 0.10):.0%} | {np.mean(np.abs(r) <= 0.15):.0%} |'
        )


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else str(SHIPPED))
