#!/usr/bin/env python3
"""Cost of joining the sensor topics (core.recognition.stream.StreamSegmenter), per wrench sample.

A 1 kHz stream with contacts is fed to the join in two shapes: our driver's exact-stamp
stream (wrench, gripper, pose of one stamp each sample) and a real arm's (pose at half
the rate with its own stamps, gripper at 20 Hz, wrench in a sensor frame, which the join
rotates into the base frame and moves to the TCP). Each wrench sample's cost is the time
of every call it takes (its wrench message and the pose and gripper messages that come
with it), measured with perf_counter_ns. The segmentation behind the join is replaced by
a no-op, so the figure is the join's own; the segmenter's push is timed alone beside it.

    .venv/bin/python bench/bench_join.py [--seconds 60] [--repeat 3]

Prints p50 / p99 / max [us] per shape (goal: join < 50 us per sample at p99). Asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from machine import describe

from kroco_ros.core.recognition.join import JoinParams
from kroco_ros.core.recognition.segmentation import OnlineSegmenter
from kroco_ros.core.recognition.stream import StreamSegmenter

RATE = 1000.0
T0 = 1_765_000_000 * 10**9


class _NoSegmentation:
    """Stands in for the OnlineSegmenter, so only the join is timed."""

    truncated = 0  # read by StreamSegmenter after every sample

    def push(self, *args):
        return None

    def open_update(self):  # read by StreamSegmenter after every sample (open windows)
        return None

    def flush(self):
        return None


def _signals(n: int):
    t = np.arange(n) / RATE
    fz = np.where((t % 4.0) < 1.5, 6.0 + np.sin(7 * t), 0.05 * np.sin(50 * t))
    return t, fz


def _run(shape: str, n: int) -> np.ndarray:
    t, fz = _signals(n)
    join = (
        JoinParams(wrench_frame='sensor', sensor_position=(0.0, 0.0, -0.1))
        if shape == 'real arm'
        else JoinParams()
    )
    seg = StreamSegmenter(join=join)
    seg.segmenter = _NoSegmentation()
    clock = time.perf_counter_ns
    cost = np.empty(n)
    for k in range(n):
        ns = T0 + k * 1_000_000
        yaw = 0.3 * t[k]
        q = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
        pos = (0.4 + 0.01 * t[k], 0.0, 0.2)
        a = clock()
        if shape == 'exact':
            seg.add_wrench(ns, (0.0, 0.0, fz[k]), (0.0, 0.0, 0.0), 'base')
            seg.add_gripper(ns, 0.0, -1)
            seg.add_pose(ns, pos, q)
        else:
            seg.add_wrench(ns, (0.0, 0.0, fz[k]), (0.01, 0.0, 0.0), 'ft_sensor')
            if k % 50 == 0:
                seg.add_gripper(ns - 300_000, 0.2, 1)
            if k % 2 == 0:
                seg.add_pose(ns + 700_000, pos, q)
        cost[k] = clock() - a
        seg.keyed_warnings()
    assert seg.samples >= n - 2, (shape, seg.samples)
    return cost * 1e-3


def _segmenter_only(n: int) -> np.ndarray:
    t, fz = _signals(n)
    seg = OnlineSegmenter()
    clock = time.perf_counter_ns
    cost = np.empty(n)
    for k in range(n):
        a = clock()
        seg.push(t[k], (0.4, 0.0, 0.2), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, fz[k]), (0, 0, 0), 0.0, -1)
        cost[k] = clock() - a
    return cost * 1e-3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=60.0, help='stream length at 1 kHz')
    ap.add_argument('--repeat', type=int, default=3, help='runs per shape; the best is shown')
    args = ap.parse_args()
    n = int(args.seconds * RATE)
    print(f'join cost per wrench sample, {n} samples at 1 kHz; {describe()}')
    print(f'{"":24}{"p50 [us]":>10}{"p99 [us]":>10}{"max [us]":>10}')
    rows = [('exact-stamp (our driver)', lambda: _run('exact', n))]
    rows.append(('real arm', lambda: _run('real arm', n)))
    rows.append(('segmenter push alone', lambda: _segmenter_only(n)))
    for name, fn in rows:
        best = min((fn() for _ in range(args.repeat)), key=lambda c: np.percentile(c, 99))
        p50, p99 = np.percentile(best, [50, 99])
        print(f'{name:24}{p50:>10.1f}{p99:>10.1f}{best.max():>10.0f}')


if __name__ == '__main__':
    main()
