"""Why a teaching-style family fails when held out (issue 19 item 2), and how many
corrections it takes (item 3): for each family named, a model trained without it labels
its windows, and the features where its windows lie farthest from the training windows of
their own skill are printed, in standard deviations of those. Then a teacher of that
family streams its windows in random order (`--streams` orders) and corrects the first k
the model gets wrong, the model retrained after each as the classifier does
(`SkillModel.retrained`); the accuracy on the family's windows after the last correction
(those not yet streamed) is printed per k.

    .venv/bin/python bench/bench_family_shift.py [DATASET] [--families crank,search,let_go]
        [--corrections 0,1,2,3,5] [--streams 10]
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'bench'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')  # (no ROS here)

from machine import describe  # noqa: E402

from kroco_ros.core.recognition.dataset import read_dataset  # noqa: E402
from kroco_ros.core.recognition.features import FEATURE_NAMES  # noqa: E402
from kroco_ros.core.recognition.model import SkillModel, default_model_path  # noqa: E402
from kroco_ros.core.recognition.training import windows_from_dataset  # noqa: E402

DATASET = ROOT / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('dataset', nargs='?', default=str(DATASET))
    ap.add_argument('--families', default='crank,search,let_go')
    ap.add_argument('--top', type=int, default=5, help='features shown per skill')
    ap.add_argument('--corrections', default='0,1,2,3,5', help='corrections per stream (k)')
    ap.add_argument('--streams', type=int, default=10, help='random orders per k')
    args = ap.parse_args()
    tw = windows_from_dataset(read_dataset(args.dataset))
    Z, y, fam = tw.features, np.array(tw.skills), [f.split('+') for f in tw.families]
    C = SkillModel.load(default_model_path()).C_
    print(f'{len(y)} windows, C = {C:g}; {describe()}')
    for name in args.families.split(','):
        held = np.array([name in f for f in fam])
        if not held.any():
            print(f'{name}: no window of this family')
            continue
        m = SkillModel(C=C).fit(Z[~held], y[~held].tolist())
        said = m.predict(Z[held])
        taken = collections.Counter(f'{t} -> {p}' for t, p in zip(y[held], said) if t != p)
        print(
            f'{name}: {held.sum()} windows, {np.mean(said == y[held]):.1%} right; '
            + ', '.join(f'{k} {n}' for k, n in taken.most_common(4))
        )
        for skill in sorted(set(y[held])):
            own, them = Z[~held & (y == skill)], Z[held & (y == skill)]
            if len(own) < 3:
                continue
            d = (them.mean(0) - own.mean(0)) / (own.std(0) + 1e-12)
            top = np.argsort(-np.abs(d))[: args.top]
            print(f'  {skill}: ' + ', '.join(f'{FEATURE_NAMES[i]} {d[i]:+.1f} sd' for i in top))
        curve = []
        for k in (int(v) for v in args.corrections.split(',')):
            acc = [
                _after_corrections(m, Z, y, np.flatnonzero(held), k, seed)
                for seed in range(args.streams)
            ]
            acc = [a for a in acc if a is not None]
            curve.append(f'{k}: {np.mean(acc):.1%}' if acc else f'{k}: (no window left)')
        print('  after k corrections, the rest of the family: ' + ', '.join(curve))


def _after_corrections(base, Z, y, family, k: int, seed: int) -> float | None:
    """Accuracy on the family's windows not yet streamed once the teacher has corrected
    the first k wrong labels of one random order (None when none is left)."""
    order = np.random.default_rng(seed).permutation(family)
    model, corrected, seen = base, [], 0
    for i in order:
        if len(corrected) >= k:
            break
        seen += 1
        if model.predict(Z[i : i + 1])[0] != y[i]:
            corrected.append(i)
            model = base.retrained(Z[corrected], y[corrected].tolist())
    rest = order[seen:]
    return float(np.mean(model.predict(Z[rest]) == y[rest])) if len(rest) else None


if __name__ == '__main__':
    main()
