"""Label latency of one contact window, from raw samples to skill and probabilities.

    .venv/bin/python bench/bench_label.py [--repeat N]

What the classifier does per window on its hot path (resample onto the 50 Hz grid, Table
I features, SVM probabilities), for the shipped dataset's 50 Hz windows and for 1 kHz
windows of 1 s and 10 s (synthetic demonstrations, tests/support/synthetic_skills.py). Prints the
median and p99 in microseconds, of the wall time and of the labelling thread's CPU time.
Runs against whatever kroco_ros is on sys.path: with `PYTHONPATH=OTHER_TREE/src` it
measures another tree (before/after a change), through
`core.recognition.classifier.SkillClassifier.label`, what the classifier node calls.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.append(str(ROOT / 'tests'))  # the tests' support code
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

# E402 below: imported after sys.path adds tests/ (and the environment is set).
import numpy as np  # noqa: E402

import kroco_ros  # noqa: E402
from kroco_ros.core.recognition.dataset import read_dataset  # noqa: E402
from kroco_ros.core.recognition.model import SkillModel, default_model_path  # noqa: E402
from kroco_ros.core.recognition.segmentation import segment  # noqa: E402
from kroco_ros.core.skills import SKILLS  # noqa: E402


def _labeller(model):
    from kroco_ros.core.recognition.classifier import SkillClassifier

    return 'SkillClassifier.label', SkillClassifier(model).label


def _times(fn, windows, repeat):
    """Wall and CPU time (this thread's) of every label [us]: on a shared machine the wall
    time's tail is mostly waiting for a core, the CPU time is what the label costs."""
    wall, cpu = [], []
    for r in range(repeat):
        for i, w in enumerate(windows):
            t0, c0 = time.perf_counter_ns(), time.thread_time_ns()
            fn(w, r * len(windows) + i)
            cpu.append(time.thread_time_ns() - c0)
            wall.append(time.perf_counter_ns() - t0)
    return np.array(wall) / 1e3, np.array(cpu) / 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=20)
    args = ap.parse_args()
    from support.synthetic_skills import random_demo

    model = SkillModel.load(default_model_path())
    name, fn = _labeller(model)
    ds = read_dataset(ROOT / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5')
    w50 = [max(segment(it.samples), key=lambda s: s.duration) for it in ds.interactions]
    w50 = [w for w in w50 if len(w) > 2]
    rng = np.random.default_rng(0)
    w1k = []
    for s in SKILLS:
        ws = segment(random_demo(s, rng).sample(1000.0, rng))
        if ws:
            w1k.append(max(ws, key=lambda s: s.duration))
    long = []
    for w in w1k:  # a 10 s window at 1 kHz: the same skill, held ten times longer
        k = int(10.0 * 1000) // len(w) + 1
        parts = [w.slice(0, len(w))] * k
        from kroco_ros.core.samples import Samples

        cat = Samples.concatenate(parts)
        cat = Samples(
            np.arange(len(cat)) / 1000.0,
            cat.position,
            cat.orientation,
            cat.force,
            cat.torque,
            cat.gripper_width,
            cat.grasp_status,
        ).slice(0, 10_000)
        long.append(cat)
    fn(w50[0], -1)  # first-call costs
    from machine import describe

    print(f'kroco_ros {kroco_ros.__file__}; {name}')
    print(f'{describe()} before')
    for label, ws in (
        ('dataset windows, 50 Hz', w50),
        ('1 kHz windows (~1-3 s)', w1k),
        ('10 s windows at 1 kHz', long),
    ):
        us, cpu = _times(fn, ws, args.repeat if len(ws) < 100 else max(1, args.repeat // 10))
        print(
            f'{label:26s} n={len(us):5d}  median {np.median(us):7.0f} us  '
            f'p99 {np.percentile(us, 99):7.0f} us  (CPU time: median {np.median(cpu):5.0f} us, '
            f'p99 {np.percentile(cpu, 99):5.0f} us)'
        )
    print(f'load average {os.getloadavg()[0]:.2f} after')


if __name__ == '__main__':
    main()
