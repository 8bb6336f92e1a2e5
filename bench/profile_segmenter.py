#!/usr/bin/env python3
"""Where the segmenter's time goes per message, without ROS in the way.

A stream of our driver's shape (wrench, gripper, pose with one stamp each sample, at
--rate Hz, contacts of 1.5 s every 4 s) is serialised to CDR bytes once with rclpy, then
fed to the segmenter's own path (messages/sensors.SensorInput, as nodes/segmenter.py
calls it) with perf_counter counters around each stage: decoding the CDR, the join and
checks (StreamSegmenter with a no-op segmentation), the whole handle (decode, join,
segmentation), and turning the windows and open updates into ContactWindow messages.
The rest of a live segmenter's CPU (bench/bench_graph.py's share over the messages it
received) is the executor's and the middleware's: taking each message out of DDS.

    .venv/bin/python bench/profile_segmenter.py [--seconds 60] [--rate 1000]

Prints us per message (p50 / p99) and the CPU share of one core each stage costs at the
rate. Asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from machine import describe

T0 = 1_765_000_000 * 10**9


def _messages(n: int, rate: float):
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from rclpy.serialization import serialize_message

    from kroco_msgs.msg import GripperState
    from kroco_ros.messages.convert import ns_to_time

    w, p, g = WrenchStamped(), PoseStamped(), GripperState()
    for m in (w, p, g):
        m.header.frame_id = 'base'
    out = []
    for k in range(n):
        t = k / rate
        stamp = ns_to_time(T0 + round(t * 1e9))
        w.header.stamp = p.header.stamp = g.header.stamp = stamp
        w.wrench.force.z = 6.0 + math.sin(7 * t) if (t % 4.0) < 1.5 else 0.05 * math.sin(50 * t)
        p.pose.position.x = 0.4 + 0.01 * t
        p.pose.orientation.z, p.pose.orientation.w = math.sin(0.15 * t), math.cos(0.15 * t)
        g.width, g.grasp_status = 0.0, -1
        out += [
            ('wrench', serialize_message(w)),
            ('gripper', serialize_message(g)),
            ('pose', serialize_message(p)),
        ]
    return out


def _stage(msgs, make, call) -> np.ndarray:
    target = make()
    clock = time.perf_counter_ns
    cost = np.empty(len(msgs))
    for i, (part, buf) in enumerate(msgs):
        a = clock()
        call(target, part, buf)
        cost[i] = clock() - a
    return cost * 1e-3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=60.0)
    ap.add_argument('--rate', type=float, default=1000.0)
    args = ap.parse_args()
    from kroco_ros.messages import convert
    from kroco_ros.messages.convert import window_to_msg
    from kroco_ros.messages.sensors import SensorConfig, SensorInput

    n = int(args.seconds * args.rate)
    msgs = _messages(n, args.rate)
    config = SensorConfig.from_parameters({})
    decoders = {
        'wrench': convert.decode_wrench_frame,
        'pose': convert.decode_pose,
        'gripper': convert.decode_gripper,
    }

    class _NoSegmentation:
        truncated = 0

        def push(self, *a):
            return None

        def open_update(self):
            return None

        def flush(self):
            return None

    def join_only():
        s = SensorInput(config, epoch_ns=None, arrival_clock=time.monotonic_ns)
        s.stream.segmenter = _NoSegmentation()
        return s

    def full():
        return SensorInput(config, epoch_ns=None, arrival_clock=time.monotonic_ns)

    def node_path(s, part, buf):
        # As Segmenter._callback: the windows and open updates become messages.
        for w in s.handle(part, buf):
            window_to_msg(w, 1, 'base', s.stream.epoch_ns)
        for start, first, so_far in s.stream.take_updates():
            window_to_msg(so_far, 1, 'base', s.stream.epoch_ns, (start, first))
        s.stream.keyed_warnings()

    stages = [
        ('decode CDR', lambda: None, lambda _, part, buf: decoders[part](buf)),
        ('decode + join + checks', join_only, lambda s, part, buf: s.handle(part, buf)),
        ('+ segmentation', full, lambda s, part, buf: s.handle(part, buf)),
        ('+ window messages', full, node_path),
    ]
    print(
        f'segmenter path per message, {len(msgs)} messages ({args.seconds:g} s at '
        f'{args.rate:g} Hz x 3 topics); {describe()}'
    )
    print(f'{"":26}{"p50 [us]":>10}{"p99 [us]":>10}{"mean [us]":>10}{"core share":>12}')
    for name, make, call in stages:
        best = min((_stage(msgs, make, call) for _ in range(3)), key=np.mean)
        p50, p99 = np.percentile(best, [50, 99])
        share = best.sum() * 1e-6 / args.seconds * 100
        print(f'{name:26}{p50:>10.1f}{p99:>10.1f}{best.mean():>10.1f}{share:>11.1f}%')


if __name__ == '__main__':
    main()
