#!/usr/bin/env python3
"""The graph at wrist-sensor rates above 1 kHz (issue 21 item 2): 2 kHz, 5 kHz, ...

For each `--rates` value a recording is made from a source recording (default
bags/teaching_session) as a fast sensor and a real arm publish it: the wrench at that
rate (linearly interpolated between the source's samples, with fresh white noise on every
sample, 0.06 N / 0.003 Nm as sim/scenes.yaml's strain gauge), the pose at `--pose-hz`
(500) with stamps of its own (a quarter period off the wrench's) and the gripper at
`--gripper-hz` (30). Then bench_replay.run_rate plays it through kroco-segmenter and
kroco-classifier, each its own process, with `kroco bag play` at 1x, and the windows and
labels they publish are compared with `kroco label`'s offline result on the same
recording (boundaries within one wrench period, same skills), with the samples received,
segmented and dropped and each process's CPU share.

    .venv/bin/python bench/bench_rates.py [--rates 1000 2000 5000] [--seconds 30]
        [--speeds 1 2 5 10]

`--speeds` replays each recording faster (issue 21 item 3: a 1 kHz recording at 5x and
10x). Asserts nothing; prints one line per rate and speed, and those that held.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '88')

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'bench'))

FORCE_NOISE_N, TORQUE_NOISE_NM = 0.06, 0.003


def _source(bag: Path, seconds: float):
    """The source's samples (t [ns], wrench (n, 6), pose (n, 7), gripper (n, 2)) of one
    stamp each, the first `seconds`."""
    from kroco_ros.bags.reader import BagReader
    from kroco_ros.messages.convert import decode_gripper, decode_pose, decode_wrench

    dec = {'/wrench': decode_wrench, '/pose': decode_pose, '/gripper': decode_gripper}
    parts: dict[str, dict[int, tuple]] = {t: {} for t in dec}
    for topic, _t, data in BagReader(bag).messages(list(dec)):
        ns, *values = dec[topic](data)
        parts[topic][ns] = tuple(values)
    stamps = sorted(set(parts['/wrench']) & set(parts['/pose']) & set(parts['/gripper']))
    stamps = [s for s in stamps if s - stamps[0] <= seconds * 1e9]
    t = np.array(stamps, dtype=np.int64)
    wrench = np.array([[*parts['/wrench'][s][0], *parts['/wrench'][s][1]] for s in stamps])
    pose = np.array([[*parts['/pose'][s][0], *parts['/pose'][s][1]] for s in stamps])
    grip = np.array([parts['/gripper'][s] for s in stamps], dtype=float)
    return t, wrench, pose, grip


def write_fast(out: Path, src, rate: float, pose_hz: float, gripper_hz: float, seed: int) -> int:
    """The source as a `rate` Hz sensor and a real arm's pose and gripper publish it;
    returns the number of wrench messages."""
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from rclpy.serialization import serialize_message

    from kroco_msgs.msg import GripperState
    from kroco_ros.bags.writer import BagWriter
    from kroco_ros.messages.convert import ns_to_time

    t, wrench, pose, grip = src
    rng = np.random.default_rng(seed)
    rel = (t - t[0]).astype(float)

    def stamps(hz: float, offset: float) -> np.ndarray:
        return np.arange(offset, rel[-1], 1e9 / hz)

    msgs = []
    tw = stamps(rate, 0.0)
    W = np.column_stack([np.interp(tw, rel, wrench[:, j]) for j in range(6)])
    W[:, :3] += rng.normal(0.0, FORCE_NOISE_N, (len(tw), 3))
    W[:, 3:] += rng.normal(0.0, TORQUE_NOISE_NM, (len(tw), 3))
    msg = WrenchStamped()
    msg.header.frame_id = 'base'
    for s, w in zip(tw, W):
        ns = int(t[0] + s)
        msg.header.stamp = ns_to_time(ns)
        f, m = msg.wrench.force, msg.wrench.torque
        f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in w)
        msgs.append((ns + 100_000, 0, serialize_message(msg)))
    tp = stamps(pose_hz, 0.25e9 / pose_hz)
    P = np.column_stack([np.interp(tp, rel, pose[:, j]) for j in range(7)])
    P[:, 3:] /= np.linalg.norm(P[:, 3:], axis=1, keepdims=True)
    pm = PoseStamped()
    pm.header.frame_id = 'base'
    for s, p in zip(tp, P):
        ns = int(t[0] + s)
        pm.header.stamp = ns_to_time(ns)
        pm.pose.position.x, pm.pose.position.y, pm.pose.position.z = (float(v) for v in p[:3])
        o = pm.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in p[3:])
        msgs.append((ns + 1_000_000, 1, serialize_message(pm)))  # a pose arrives late
    tg = stamps(gripper_hz, 0.0)
    gm = GripperState()
    for s in tg:
        k = min(int(np.searchsorted(rel, s)), len(rel) - 1)
        ns = int(t[0] + s)
        gm.header.stamp = ns_to_time(ns)
        gm.width, gm.grasp_status = float(grip[k, 0]), int(grip[k, 1])
        msgs.append((ns + 2_000_000, 2, serialize_message(gm)))
    msgs.sort(key=lambda x: x[0])
    types = (
        ('/wrench', 'geometry_msgs/msg/WrenchStamped'),
        ('/pose', 'geometry_msgs/msg/PoseStamped'),
        ('/gripper', 'kroco_msgs/msg/GripperState'),
    )
    with BagWriter(out) as writer:
        cid = [writer.add_topic(name, kind) for name, kind in types]
        for at, topic, data in msgs:
            writer.write(cid[topic], at, data)
    return len(tw)


def _spans(windows) -> list[tuple[float, float]]:
    return [(round(a, 2), round(b, 2)) for a, b, _ in windows]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--source', default=str(ROOT / 'bags' / 'teaching_session'))
    ap.add_argument('--model', default=str(ROOT / 'bags' / 'teaching_session_model.npz'))
    ap.add_argument('--rates', nargs='+', type=float, default=[1000.0, 2000.0, 5000.0])
    ap.add_argument('--seconds', type=float, default=30.0, help='of the source recording')
    ap.add_argument('--pose-hz', type=float, default=500.0)
    ap.add_argument('--gripper-hz', type=float, default=30.0)
    ap.add_argument(
        '--speeds',
        nargs='+',
        type=float,
        default=[1.0],
        help='replay speeds (kroco bag play --rate)',
    )
    args = ap.parse_args()

    import rclpy
    from bench_replay import compare, run_rate
    from machine import describe
    from rclpy.executors import SingleThreadedExecutor

    from kroco_ros.bags.offline import label_bag
    from kroco_ros.core.recognition.model import SkillModel

    model = SkillModel.load(args.model)
    src = _source(Path(args.source), args.seconds)
    print(f'{describe()}; source {args.source}, {len(src[0])} samples, first {args.seconds:g} s')
    rclpy.init()
    node = rclpy.create_node('bench_rates')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    held: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        for rate in args.rates:
            bag = Path(tmp) / f'fast_{rate:g}'
            n = write_fast(bag, src, rate, args.pose_hz, args.gripper_hz, seed=int(rate))
            offline = label_bag(bag, model)
            off = {
                'windows': [(w.start, w.end, w.samples) for w in offline.windows],
                'labels': [w.skill for w in offline.windows],
            }
            for speed in args.speeds:
                r = run_rate(bag, Path(args.model), speed, node, ex, tmp)
                verdict = compare(off, r, 1.0 / rate)
                rec = r['received']
                lossless = bool(rec) and rec[0] == n and r['dropped'] == 0
                print(
                    f'{rate:6.0f} Hz wrench at {speed:g}x ({n} messages, pose {args.pose_hz:g} '
                    f'Hz, gripper {args.gripper_hz:g} Hz): received {rec or "?"}, segmented '
                    f'{r["segmented"]}, dropped {r["dropped"]}: {"lossless" if lossless else "LOST"}; '
                    f'CPU segmenter {r["cpu_seg"]:.0%}, classifier {r["cpu_cls"]:.0%}; '
                    f'{len(r["windows"])} windows, offline {len(off["windows"])}: {verdict}  '
                    f'[{r["played"]}]',
                    flush=True,
                )
                for w in r['warnings']:
                    print(f'          segmenter: {w}', flush=True)
                if verdict != 'same':
                    print(f'          offline: {_spans(off["windows"])}')
                    print(f'          live:    {_spans(r["windows"])}')
                    print(f'          labels offline {off["labels"]}, live {r["labels"]}')
                if verdict == 'same' and lossless:
                    held.append(f'{rate:g} Hz at {speed:g}x')
    print('nothing lost and the offline windows and labels: ' + (', '.join(held) or 'none'))
    ex.shutdown()
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
