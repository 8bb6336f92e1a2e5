"""Recognition benchmark: the paper's pipeline beside two general time-series classifiers.

    .venv/bin/python bench/bench_recognition.py [DATASET] [--markdown] [--json OUT]

On the shipped dataset (src/kroco_ros/data/kroco_sim.h5; a synthetic stand-in from
tests/support/synthetic_skills.py if it is missing, said so in the output), with the same
stratified 5-fold split for every method:
  - paper: Table I features -> MinMaxScaler -> RBF SVM (C by 5-fold CV), probabilities
  - MiniRocket-style random convolution kernels + ridge (bench/peers/minirocket.py)
  - 1-NN with multivariate DTW (bench/peers/dtw.py)
Reported: 5-fold accuracy, training time on all windows (from raw windows, and for the
paper also from precomputed features, the figure the paper's 1.39 s compares to), and
per-window prediction latency from a raw window (p50 / p99).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / 'src'), str(ROOT / 'tests')]  # tests/ for its support code
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')  # no ROS here, but
os.environ.setdefault('ROS_DOMAIN_ID', '77')  # keep the house rule

# E402 below: imported after sys.path puts this checkout's src/ and tests/ first.
import numpy as np  # noqa: E402
from machine import describe  # noqa: E402

from kroco_ros.core.recognition.dataset import read_dataset  # noqa: E402
from kroco_ros.core.recognition.features import extract_many  # noqa: E402
from kroco_ros.core.recognition.model import SkillModel  # noqa: E402
from kroco_ros.core.recognition.svm import choose_c  # noqa: E402
from kroco_ros.core.recognition.training import (  # noqa: E402
    held_out_predictions,
    labels,
    stratified_folds,
    windows_from_dataset,
)

SHIPPED = ROOT / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'
PAPER = {'accuracy': 0.9618, 'train_s': 1.39, 'predict_s': 3e-4}


def _latency(predict_one, windows, repeats: int) -> dict:
    """Wall-clock and CPU-time percentiles of one label (the wall-clock tail on a shared
    machine is mostly waiting for a core)."""
    t, c = [], []
    for _ in range(repeats):
        for w in windows:
            c0, t0 = time.process_time(), time.perf_counter()
            predict_one(w)
            t.append(time.perf_counter() - t0)
            c.append(time.process_time() - c0)
    t, c = np.asarray(t), np.asarray(c)
    return {
        'p50_s': float(np.percentile(t, 50)),
        'p99_s': float(np.percentile(t, 99)),
        'cpu_p50_s': float(np.percentile(c, 50)),
        'cpu_p99_s': float(np.percentile(c, 99)),
    }


def bench_paper(tw, y, folds) -> dict:
    Z = extract_many(tw.windows)
    C, _ = choose_c(Z, y)
    correct = int((held_out_predictions(Z, y, C, folds) == y).sum())
    fit = []
    for _ in range(5):
        t0 = time.perf_counter()
        SkillModel(C=C).fit(Z, tw.skills)
        fit.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    SkillModel(C=C).fit(extract_many(tw.windows), tw.skills)
    raw = time.perf_counter() - t0
    model = SkillModel(C=C).fit(Z, tw.skills)
    # The live worst case: 10 s contact windows sampled at 1 kHz (the driver's top rate).
    from kroco_ros.core.recognition.segmentation import segment
    from support.synthetic_skills import random_demo

    rng = np.random.default_rng(1)
    long_1khz = []
    for skill in ('press_and_slide', 'contour', 'turn', 'hand_over'):
        d = random_demo(skill, rng)
        d.t_contact = 10.0
        long_1khz.append(max(segment(d.sample(1000.0, rng)), key=lambda s: s.duration))
    lat_long = _latency(model.label, long_1khz, 50)
    return {
        'name': f'paper: Table I + MinMax + RBF SVM (C={C:g})',
        'accuracy': correct / len(y),
        'train_s': min(fit),
        'train_from_windows_s': raw,
        **_latency(model.label, tw.windows, 5),
        'long_1khz_window': {'n_samples': [len(w) for w in long_1khz], **lat_long},
    }


def bench_peer(name, make, tw, y, folds, latency_windows) -> dict:
    wins = tw.windows
    correct = 0
    for tr, te in folds:
        clf = make().fit([wins[i] for i in tr], y[tr])
        correct += int((clf.predict([wins[i] for i in te]) == y[te]).sum())
    t0 = time.perf_counter()
    clf = make().fit(wins, y)
    train = time.perf_counter() - t0
    return {
        'name': name,
        'accuracy': correct / len(y),
        'train_s': train,
        'train_from_windows_s': train,
        **_latency(lambda w: clf.predict([w]), latency_windows, 1),
    }


def table(rows: list[dict], n: int) -> str:
    out = [
        '| method | 5-fold accuracy | training, all windows | prediction per window p50 / p99 '
        '(wall clock) | CPU time p50 / p99 |',
        '|---|---|---|---|---|',
        f'| paper (KROCO, 400 windows, its machine) | {100 * PAPER["accuracy"]:.2f} % | '
        f'{PAPER["train_s"]:.2f} s | {PAPER["predict_s"] * 1e3:.2f} ms (overall) | - |',
    ]
    for r in rows:
        train = f'{r["train_s"]:.3f} s'
        if abs(r['train_from_windows_s'] - r['train_s']) > 1e-9:
            train += f' (from raw windows {r["train_from_windows_s"]:.3f} s)'
        out.append(
            f'| {r["name"]} | {100 * r["accuracy"]:.2f} % | {train} | '
            f'{r["p50_s"] * 1e3:.3f} / {r["p99_s"] * 1e3:.3f} ms | '
            f'{r["cpu_p50_s"] * 1e3:.3f} / {r["cpu_p99_s"] * 1e3:.3f} ms |'
        )
    return '\n'.join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('dataset', nargs='?', default=str(SHIPPED))
    ap.add_argument('--json', metavar='OUT', help='also write the figures as JSON')
    ap.add_argument('--skip', nargs='*', default=[], choices=['minirocket', 'dtw'])
    a = ap.parse_args(argv)
    path = Path(a.dataset)
    note = ''
    if not path.exists() and path == SHIPPED:
        from kroco_ros.core.recognition.dataset import write_dataset
        from support.synthetic_skills import make_interactions

        path = Path(tempfile.mkdtemp()) / 'synthetic.h5'
        write_dataset(path, make_interactions(50, seed=0))
        note = (
            f'NOTE: {SHIPPED.name} is not there; this run used 400 SYNTHETIC windows from '
            f'tests/support/synthetic_skills.py'
        )
        print(note)
    tw = windows_from_dataset(read_dataset(path))
    print(tw.summary())
    y = labels(tw.skills)
    folds = stratified_folds(y, 5)
    rows = [bench_paper(tw, y, folds)]
    print(table(rows, len(y)), flush=True)
    from peers.dtw import DtwNearestNeighbour
    from peers.minirocket import MiniRocketClassifier

    lat_windows = tw.windows[:: max(1, len(tw.windows) // 80)]
    if 'minirocket' not in a.skip:
        rows.append(
            bench_peer(
                'MiniRocket-style kernels + ridge', MiniRocketClassifier, tw, y, folds, lat_windows
            )
        )
    if 'dtw' not in a.skip:
        rows.append(
            bench_peer('1-NN multivariate DTW', DtwNearestNeighbour, tw, y, folds, lat_windows)
        )
    print()
    print(
        f'{path.name}: {len(y)} windows, {len(set(tw.skills))} skills, same 5 folds for all; '
        f'machine: {describe()}'
    )
    print(table(rows, len(y)))
    lw = rows[0]['long_1khz_window']
    print(
        f'paper pipeline on 10 s windows at 1 kHz ({lw["n_samples"][0]} samples): '
        f'p50 {lw["p50_s"] * 1e3:.3f} ms, p99 {lw["p99_s"] * 1e3:.3f} ms per window wall clock; '
        f'CPU time p50 {lw["cpu_p50_s"] * 1e3:.3f} ms, p99 {lw["cpu_p99_s"] * 1e3:.3f} ms'
    )
    if a.json:
        Path(a.json).write_text(
            json.dumps(
                {
                    'dataset': str(path),
                    'note': note,
                    'n_windows': len(y),
                    'paper': PAPER,
                    'rows': rows,
                },
                indent=1,
            )
        )
    return 0


if __name__ == '__main__':
    sys.exit(main())
