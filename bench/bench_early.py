"""Early recognition (issue 22): accuracy against the share of the contact seen and
against seconds since its start, by 5-fold cross-validation over the windows.

    .venv/bin/python bench/bench_early.py [DATASET] [--folds 5] [--plot OUT.png]

In each fold, a prefix model (core/recognition/prefix.py: the training windows' prefixes)
and the final model are fitted on four fifths of the windows; each held-out window is
cut at 10 % to 100 % of its duration and after 0.25 to 2 s, and the prefix model labels
each cut as the classifier labels an open window (a cut of less than two samples, or one
too short to measure, counts as wrong). Printed beside: the final model on the whole
windows, the share of it reached with half the contact seen (goal 85 %), and always naming
the most common skill. The peer the issue asks for (tslearn's non-myopic classifier,
TEASER) is not run here yet.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'bench'))

from machine import describe  # noqa: E402
from plots import finish, pyplot  # noqa: E402

from kroco_ros.core.recognition.dataset import read_dataset  # noqa: E402
from kroco_ros.core.recognition.features import extract  # noqa: E402
from kroco_ros.core.recognition.model import SkillModel, default_model_path  # noqa: E402
from kroco_ros.core.recognition.prefix import prefix, prefix_training_set  # noqa: E402
from kroco_ros.core.recognition.training import windows_from_dataset  # noqa: E402

DATASET = ROOT / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'
FRACTIONS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
SECONDS = (0.25, 0.5, 1.0, 2.0)


def _right(model, window, skill) -> bool:
    if len(window) < 2 or window.duration <= 0:
        return False
    try:
        return bool(model.predict(extract(window)[None])[0] == skill)
    except ValueError:
        return False


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('dataset', nargs='?', default=str(DATASET))
    ap.add_argument('--folds', type=int, default=5)
    ap.add_argument('--plot', default=None)
    args = ap.parse_args()
    tw = windows_from_dataset(read_dataset(args.dataset))
    y, W = np.array(tw.skills), tw.windows
    C = SkillModel.load(default_model_path()).C_
    order = np.random.default_rng(0).permutation(len(y))
    by_fraction = {f: [] for f in FRACTIONS}
    by_seconds = {s: [] for s in SECONDS}
    final = []
    t0 = time.perf_counter()
    for test in np.array_split(order, args.folds):
        train = np.setdiff1d(order, test)
        Zp, sp = prefix_training_set([W[i] for i in train], y[train].tolist())
        early = SkillModel(C=C).fit(Zp, sp)
        whole = SkillModel(C=C).fit(tw.features[train], y[train].tolist())
        for i in test:
            w = W[i]
            final.append(whole.predict(tw.features[i][None])[0] == y[i])
            for f in FRACTIONS:
                by_fraction[f].append(_right(early, prefix(w, f * w.duration), y[i]))
            for s in SECONDS:
                by_seconds[s].append(_right(early, prefix(w, s), y[i]))
    took = time.perf_counter() - t0
    acc_final = float(np.mean(final))
    common = max(np.mean(y == s) for s in set(y))
    print(f'{len(y)} windows, {args.folds}-fold, C = {C:g} ({took:.0f} s); {describe()}')
    print(
        f'final model, whole windows: {acc_final:.1%}; always the most common skill: {common:.1%}'
    )
    for f, v in by_fraction.items():
        print(f'  {f:4.0%} of the contact seen: {np.mean(v):6.1%}')
    for s, v in by_seconds.items():
        print(f'  {s:4.2f} s after its start:   {np.mean(v):6.1%}')
    half = float(np.mean(by_fraction[0.5]))
    print(f'with half the contact seen: {half / acc_final:.0%} of the final accuracy (goal 85 %)')
    if args.plot:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(5.5, 3.6))
        ax.plot(
            [100 * f for f in FRACTIONS],
            [100 * np.mean(v) for v in by_fraction.values()],
            'o-',
            label='kroco_ros prefix model',
        )
        ax.axhline(100 * acc_final, color='k', lw=0.8, ls='--', label='final model, whole window')
        ax.axhline(100 * common, color='grey', lw=0.8, ls=':', label='most common skill')
        ax.set_xlabel('share of the contact seen [%]')
        ax.set_ylabel('accuracy [%]')
        ax.set_ylim(0, 100)
        finish(fig, ax, args.plot)


if __name__ == '__main__':
    main()
