#!/usr/bin/env python3
"""Replay a recording through kroco-segmenter and kroco-classifier at increasing rates.

For each rate (1x, 2x, 5x, ...) a fresh segmenter and classifier are started as their
own processes, `kroco bag play BAG --rate R --topics wrench pose gripper` publishes the
recording, and this script listens to contact_windows and skill_labels. Each rate's
windows and labels are compared with those at 1x (boundaries within one sample, same
skills), and printed beside what limits it: CPU share of player, segmenter and
classifier (psutil CPU seconds over the replay's wall seconds), samples the segmenter
received against those in the bag, and samples it dropped.

    .venv/bin/python bench/bench_replay.py [BAG] [--rates 1 2 5 10 20 50] [--model M]

Default BAG: bags/teaching_session with bags/teaching_session_model.npz. Asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '89')

import numpy as np
import psutil

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


class Child:
    """A process whose output is collected and whose CPU time is sampled while it runs."""

    def __init__(self, args: list[str], env: dict[str, str]):
        self.p = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
        )
        self.ps = psutil.Process(self.p.pid)
        self.lines: list[str] = []
        self.cpu = 0.0
        threading.Thread(target=lambda: self.lines.extend(self.p.stdout), daemon=True).start()

    def sample_cpu(self) -> float:
        try:
            t = self.ps.cpu_times()
            self.cpu = t.user + t.system
        except psutil.Error:
            pass
        return self.cpu

    def stop(self) -> None:
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            try:
                self.p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()


def run_rate(bag: Path, model: Path, rate: float, node, ex, xdg: str) -> dict:
    from kroco_ros.messages.convert import time_to_ns
    from kroco_ros.messages.topics import CONTACT_WINDOWS, SENSOR_TOPICS, SKILL_LABELS

    windows, labels = [], []
    subs = [
        node.create_subscription(_types()[0], CONTACT_WINDOWS, windows.append, 1000),
        node.create_subscription(_types()[1], SKILL_LABELS, labels.append, 1000),
    ]
    env = dict(os.environ, PYTHONUNBUFFERED='1', XDG_DATA_HOME=xdg)
    seg = Child(
        [
            str(BIN / 'kroco-segmenter'),
            '--ros-args',
            '--params-file',
            str(ROOT / 'config' / 'kroco.yaml'),
        ],
        env,
    )
    cls = Child(
        [
            str(BIN / 'kroco-classifier'),
            '--ros-args',
            '-p',
            f'model_path:={model}',
            '-p',
            'retrain_on_corrections:=false',
        ],
        env,
    )
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (
            node.count_publishers(CONTACT_WINDOWS) >= 1
            and node.count_subscribers(CONTACT_WINDOWS) >= 2
            and node.count_publishers(SKILL_LABELS) >= 1
        ):
            ex.spin_once(timeout_sec=0.05)
        time.sleep(0.5)
        seg0, cls0 = seg.sample_cpu(), cls.sample_cpu()
        t0 = time.monotonic()
        play = Child(
            [
                str(BIN / 'kroco'),
                'bag',
                'play',
                str(bag),
                '--rate',
                str(rate),
                '--topics',
                *SENSOR_TOPICS,
                '--wait',
                '30',
            ],
            env,
        )
        while play.p.poll() is None:
            ex.spin_once(timeout_sec=0.01)
            play.sample_cpu()
        wall = time.monotonic() - t0
        seg1, cls1 = seg.sample_cpu(), cls.sample_cpu()
        # The last window closes gap_s after its contact, then it is labelled.
        settle = time.monotonic() + 3.0
        n = -1
        while time.monotonic() < settle:
            ex.spin_once(timeout_sec=0.05)
            if len(labels) != n:
                n, settle = len(labels), max(settle, time.monotonic() + 1.0)
    finally:
        seg.stop()
        cls.stop()
        for s in subs:
            node.destroy_subscription(s)
    report = next((x for x in seg.lines if 'received wrench=' in x), '')
    m = re.search(
        r'received wrench=(\d+) pose=(\d+) gripper=(\d+); segmented (\d+) samples, '
        r'dropped (\d+)',
        report,
    )
    played = next((x for x in play.lines if x.startswith('published')), '').strip()
    # CPU shares over the span the player was publishing (its own start-up excluded).
    pm = re.search(r'published (\d+) messages in ([\d.]+) s', played)
    span = float(pm.group(2)) if pm else wall
    by_id = {lab.window_id: lab for lab in labels if not lab.provisional}  # final labels
    return {
        'rate': rate,
        'wall': wall,
        'played': played,
        'span': span,
        'msg_rate': int(pm.group(1)) / span if pm else 0.0,
        'cpu_player': play.cpu,
        'cpu_seg': (seg1 - seg0) / span,
        'cpu_cls': (cls1 - cls0) / span,
        'received': tuple(int(x) for x in m.groups()[:3]) if m else None,
        'segmented': int(m.group(4)) if m else None,
        'dropped': int(m.group(5)) if m else None,
        'warnings': [x.strip() for x in seg.lines if 'WARN' in x][:3],
        # Closed windows only: an open one (early recognition's update of a contact so
        # far, `open` true) is followed by its closed window under the same id.
        'windows': [
            (time_to_ns(w.start) * 1e-9, time_to_ns(w.end) * 1e-9, len(w.t))
            for w in windows
            if not w.open
        ],
        'open_updates': sum(1 for w in windows if w.open),
        'labels': [by_id[w.id].skill if w.id in by_id else '?' for w in windows if not w.open],
        'play_rc': play.p.returncode,
    }


def _types():
    from kroco_msgs.msg import ContactWindow, SkillLabel

    return ContactWindow, SkillLabel


def compare(ref: dict, got: dict, period: float) -> str:
    from kroco_ros.bags.offline import same_windows

    ok, why = same_windows([w[:2] for w in ref['windows']], [w[:2] for w in got['windows']], period)
    if not ok:
        return why
    if ref['labels'] != got['labels']:
        bad = [k + 1 for k, (a, b) in enumerate(zip(ref['labels'], got['labels'])) if a != b]
        return f'labels differ at windows {bad}'
    return 'same'


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', nargs='?', default=str(ROOT / 'bags' / 'teaching_session'))
    ap.add_argument('--model', default=str(ROOT / 'bags' / 'teaching_session_model.npz'))
    ap.add_argument('--rates', nargs='+', type=float, default=[1, 2, 5, 7, 10, 15, 20])
    args = ap.parse_args()

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from kroco_ros.bags.offline import label_bag
    from kroco_ros.bags.reader import BagReader
    from kroco_ros.core.recognition.model import SkillModel
    from kroco_ros.messages.topics import WRENCH

    bag = Path(args.bag)
    reader = BagReader(bag)
    wrench = reader.info.topic(WRENCH)
    offline = label_bag(bag, SkillModel.load(args.model), reader=reader)
    # One sample, from the header stamps (a driver behind real time logs them slower).
    period = float(np.median(np.concatenate([np.diff(w.t) for w in offline.segments])))
    print(
        f'{bag}: {reader.info.duration_s:.1f} s recorded, {wrench.count} samples at '
        f'{1 / period:.0f} Hz (stamps), {len(offline.windows)} windows offline',
        flush=True,
    )

    rclpy.init()
    node = rclpy.create_node('bench_replay')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    rows = []
    ref = None
    failures = 0
    with tempfile.TemporaryDirectory() as xdg:
        for rate in args.rates:
            r = run_rate(bag, Path(args.model), rate, node, ex, xdg)
            if ref is None:
                ref = r
                off = {
                    'windows': [(w.start, w.end, w.samples) for w in offline.windows],
                    'labels': [w.skill for w in offline.windows],
                }
                r['verdict'] = 'reference; offline: ' + compare(off, r, period)
            else:
                r['verdict'] = compare(ref, r, period)
            rows.append(r)
            rec = r['received']
            print(
                f'{rate:6g}x  {r["span"]:6.2f} s at {r["msg_rate"]:6.0f} msg/s  CPU: segmenter '
                f'{r["cpu_seg"]:4.0%} classifier {r["cpu_cls"]:4.0%} player '
                f'{r["cpu_player"]:4.1f} s  '
                f'received {rec[0] if rec else "?"}/{wrench.count} '
                f'segmented {r["segmented"]} dropped {r["dropped"]}  '
                f'windows {len(r["windows"])}: {r["verdict"]}  [{r["played"]}]',
                flush=True,
            )
            for w in r['warnings']:
                print(f'          segmenter: {w}', flush=True)
            failures = failures + 1 if r['verdict'] not in ('same',) and ref is not r else 0
            if failures >= 2:
                break
    ok = [r['rate'] for r in rows if r is ref or r['verdict'] == 'same']
    print(f'highest rate with the same windows and labels as 1x: {max(ok):g}x')
    ex.shutdown()
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
