"""Training cost: contact windows -> a trained skill model, and the cost of one label.

    .venv/bin/python bench/bench_training.py [DATASET] [--windows N] [--repeats R] [--json OUT]

From the contact windows of DATASET (default: the shipped src/kroco_ros/data/kroco_sim.h5;
segmenting the entries is not timed, it is the dataset reader's work), N windows (default:
all; more than the dataset holds are drawn again, said so in the output) are trained as
`kroco train` trains them: the 30 Table I features of every window, the C search (5-fold
CV over C = 1, 10, 100, 1000, whose out-of-fold decision values also calibrate the final
model), the final SVM with its Platt sigmoids, and the novelty reference. Goal (issue 8):
800 windows in under 1 s. Then the latency of one label as the classifier node computes it
(`SkillModel.label`: features, skill and probabilities, novelty), goal p99 < 1 ms.

Wall clock and this process's CPU time are both printed: on the shared 2-core machine the
wall-clock tail is mostly time spent waiting for a core.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / 'src')]
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')  # no ROS here, but
os.environ.setdefault('ROS_DOMAIN_ID', '77')  # keep the house rule

# E402 below: imported after sys.path puts this checkout's src/ first.
import numpy as np  # noqa: E402
from machine import describe  # noqa: E402

from kroco_ros.core.recognition.dataset import read_dataset  # noqa: E402
from kroco_ros.core.recognition.features import extract_many  # noqa: E402
from kroco_ros.core.recognition.model import SkillModel  # noqa: E402
from kroco_ros.core.recognition.training import windows_from_dataset  # noqa: E402

SHIPPED = ROOT / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'


def _timed(fn):
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('dataset', nargs='?', default=str(SHIPPED))
    ap.add_argument('--windows', type=int, default=0, help='windows to train on (0: all)')
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--json', metavar='OUT')
    a = ap.parse_args()

    tw = windows_from_dataset(read_dataset(a.dataset))
    n = a.windows or len(tw)
    idx = np.arange(n) % len(tw)
    windows = [tw.windows[i] for i in idx]
    skills = [tw.skills[i] for i in idx]
    note = '' if n <= len(tw) else f' (the dataset holds {len(tw)}: windows drawn again)'

    runs = []
    for _ in range(a.repeats):
        (Z, t_feat, c_feat) = _timed(lambda: extract_many(windows))
        model, t_fit, c_fit = _timed(lambda Z=Z: SkillModel(trained_on='bench').fit(Z, skills))
        runs.append((t_feat, t_fit, c_feat, c_fit))
    r = np.array(runs)
    total, cpu = r[:, 0] + r[:, 1], r[:, 2] + r[:, 3]

    lat, cpu_lat = [], []
    for _ in range(3):
        for w in tw.windows:
            c0, t0 = time.process_time(), time.perf_counter()
            model.label(w)
            lat.append(time.perf_counter() - t0)
            cpu_lat.append(time.process_time() - c0)
    lat, cpu_lat = np.array(lat), np.array(cpu_lat)
    res = {
        'machine': describe(),
        'dataset': a.dataset,
        'n_windows': n,
        'C': model.C_,
        'features_s_median': float(np.median(r[:, 0])),
        'c_search_and_fit_s_median': float(np.median(r[:, 1])),
        'total_s_median': float(np.median(total)),
        'total_s_best': float(total.min()),
        'total_cpu_s_median': float(np.median(cpu)),
        'label_p50_ms': 1e3 * float(np.percentile(lat, 50)),
        'label_p99_ms': 1e3 * float(np.percentile(lat, 99)),
        'label_cpu_p50_ms': 1e3 * float(np.percentile(cpu_lat, 50)),
        'label_cpu_p99_ms': 1e3 * float(np.percentile(cpu_lat, 99)),
        'n_labels': len(lat),
    }
    print(f'{res["machine"]}; {a.dataset}: {n} windows{note}, {a.repeats} runs')
    print(
        f'training (features + C search + final fit): median {res["total_s_median"]:.3f} s '
        f'(best {res["total_s_best"]:.3f} s; features {res["features_s_median"]:.3f} s, '
        f'C search and fit {res["c_search_and_fit_s_median"]:.3f} s); CPU time median '
        f'{res["total_cpu_s_median"]:.3f} s; C = {model.C_:g}'
    )
    print(
        f'one label (features, probabilities, novelty), {len(lat)} labels: p50 '
        f'{res["label_p50_ms"]:.3f} ms, p99 {res["label_p99_ms"]:.3f} ms wall clock; CPU '
        f'p50 {res["label_cpu_p50_ms"]:.3f} ms, p99 {res["label_cpu_p99_ms"]:.3f} ms'
    )
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
