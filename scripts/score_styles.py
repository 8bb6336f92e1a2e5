#!/usr/bin/env python3
"""Accuracy of a skill model on a simulated dataset, per teaching-style bucket.

    .venv/bin/python scripts/score_styles.py DATASET [--model MODEL]

Buckets by the entry attributes of `kroco simulate` (docs/simulation.md): pace (speed
thirds on a log scale over 0.5-2), how hard (force_scale below / above 1), how long
(dwell below / above 1), hesitation, environment and tool. The model defaults to the
shipped default model.
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np

from kroco_ros.core.recognition.dataset import read_dataset
from kroco_ros.core.recognition.model import SkillModel, default_model_path
from kroco_ros.core.recognition.training import windows_from_dataset


def _speed(v: float) -> str:
    return 'slow (0.5-0.79)' if v < 0.794 else ('fast (1.26-2)' if v > 1.26 else 'mid (0.79-1.26)')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('dataset')
    ap.add_argument('--model', default=None)
    args = ap.parse_args()
    ds = read_dataset(args.dataset)
    tw = windows_from_dataset(ds)
    model = SkillModel.load(args.model or default_model_path())
    pred = model.predict(tw.features)
    attrs = {it.key: it.attrs for it in ds.interactions}
    buckets: dict[str, dict[str, list[bool]]] = defaultdict(lambda: defaultdict(list))
    confusion: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    for key, skill, env, tool, p in zip(tw.keys, tw.skills, tw.environments, tw.tools, pred):
        a, ok = attrs[key], p == skill
        confusion[skill][p] += 1
        buckets['skill'][skill].append(ok)
        buckets['pace'][_speed(float(a['speed']))].append(ok)
        buckets['how hard']['lighter (<1)' if a['force_scale'] < 1 else 'harder (>=1)'].append(ok)
        buckets['how long']['shorter (<1)' if a['dwell'] < 1 else 'longer (>=1)'].append(ok)
        buckets['hesitation'][str(a['hesitation'])].append(ok)
        buckets['environment'][env].append(ok)
        buckets['tool'][tool].append(ok)
    n_ok = sum(p == s for p, s in zip(pred, tw.skills))
    print(
        f'{args.dataset}: {n_ok}/{len(pred)} = {100 * n_ok / max(len(pred), 1):.1f} %'
        f' ({tw.summary()})'
    )
    for group, b in buckets.items():
        print(f'\n{group}:')
        for name in sorted(b):
            v = np.array(b[name])
            print(f'  {name:22s} {v.sum():4d}/{len(v):<4d} {100 * v.mean():5.1f} %')
    print('\nconfusion (true: predicted counts):')
    for s, row in confusion.items():
        print(
            f'  {s:16s} '
            + ', '.join(f'{p} {n}' for p, n in sorted(row.items(), key=lambda x: -x[1]))
        )
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
