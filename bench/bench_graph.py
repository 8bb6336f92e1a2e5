#!/usr/bin/env python3
"""The live graph at 1 kHz: is anything lost, what does each node cost, how late are labels?

Runs kroco-driver (at --rate Hz, real time, for --duration s of simulated time),
kroco-segmenter and kroco-classifier as separate processes, as `kroco launch` does, and
listens to `skill_labels` itself. Prints, per sensor topic, the samples the driver
published and the segmenter received; each node's CPU share (CPU seconds over wall
seconds, from psutil); and the latency from the arrival of a window's last sample to
its label, whose floor is the 250 ms gap the segmenter must wait to know a contact has
ended, and what comes on top of that gap. Asserts nothing about time.

    .venv/bin/python bench/bench_graph.py [--rate 1000] [--duration 60] [--foxglove]

With --foxglove, kroco-foxglove runs beside the graph (as `kroco launch --foxglove`) on
127.0.0.1 and a Foxglove protocol client here subscribes to every channel it serves: the
graph's figures with a viewer looking, to set beside a run without.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import os
import re
import shutil
import sys
import tempfile
import threading
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '88')

import numpy as np
import psutil
from machine import describe


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--rate', type=float, default=1000.0)
    ap.add_argument('--duration', type=float, default=60.0, help='simulated seconds')
    ap.add_argument('--skills', nargs='+', default=None)
    ap.add_argument('--foxglove', action='store_true', help='with the bridge and a viewer')
    ap.add_argument(
        '--start-delay-s',
        type=float,
        default=3.0,
        help="the driver's start_delay_s: longer lets the classifier's prefix model be ready "
        'before the first contact on a loaded machine',
    )
    ap.add_argument(
        '--open-update-s',
        type=float,
        nargs='+',
        default=[None],
        help="the segmenter's open_update_s, one run each (0: no provisional labels; "
        "default: the parameter file's)",
    )
    args = ap.parse_args()
    runs = [(v, _run(args, v)) for v in args.open_update_s]
    if len(runs) > 1:
        print('bench_graph: the runs side by side (CPU share of one core from the first sample, %)')
        for v, r in runs:
            cpu = ', '.join(f'{n} {c:.1f}' for n, c in r['cpu'].items())
            print(
                f'  open_update_s {"file" if v is None else f"{v:g}"}: {cpu}; lost {r["lost"]}; '
                f'final label on top of the gap p50 {r["extra_p50"]:.1f} ms p99 '
                f'{r["extra_p99"]:.1f} ms; {r["provisional"]} provisional labels; load average '
                f'{r["load"]:.2f}'
            )
    return 0


def _run(args, open_update_s: float | None) -> dict:
    # The classifier's corrections store of this run only: the user's own would make it
    # retrain on whatever corrections are there before the first label.
    os.environ['XDG_DATA_HOME'] = tempfile.mkdtemp(prefix='kroco_bench_graph_')
    atexit.register(shutil.rmtree, os.environ['XDG_DATA_HOME'], True)

    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from kroco_msgs.msg import ContactWindow, SkillLabel
    from kroco_ros.core.skills import SKILLS
    from kroco_ros.launch import Launcher, graph_specs
    from kroco_ros.messages.convert import decode_stamp, decode_wrench, time_to_ns
    from kroco_ros.messages.topics import CONTACT_WINDOWS, SENSOR_TOPICS, SKILL_LABELS, WRENCH

    skills = args.skills or list(SKILLS)
    lines: list[str] = []
    lock = threading.Lock()

    class Capture:
        def write(self, s):
            with lock:
                lines.append(s)

        def flush(self):
            pass

    out = Capture()
    extra = {
        'driver': [
            '-p',
            f'rate_hz:={args.rate}',
            '-p',
            f'max_duration_s:={args.duration}',
            '-p',
            'skills:=[' + ','.join(skills) + ']',
            '-p',
            'repeat:=true',
            '-p',
            'exit_when_done:=true',
            '-p',
            f'start_delay_s:={args.start_delay_s}',
        ]
    }
    if open_update_s is not None:
        extra['segmenter'] = ['-p', f'open_update_s:={float(open_update_s)}']
    config = os.path.join(os.path.dirname(__file__), '..', 'config', 'kroco.yaml')
    nodes = ('driver', 'segmenter', 'classifier')
    if args.foxglove:
        nodes = (*nodes, 'foxglove')
        extra['foxglove'] = ['-p', 'port:=0']
    launcher = Launcher(graph_specs(os.path.abspath(config), extra, nodes), out=out)

    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('bench_graph', context=ctx)
    labels = []  # (label computed [ns], window end stamp [ns])
    arrivals = {}  # wrench stamp [ns] -> when it reached this process [ns]
    clock = node.get_clock()

    provisional = [0]  # open windows' labels
    durations = {}  # window id -> its final window's (start stamp, duration) [ns]
    # window id -> its first provisional label's (arrival here, window start, computed) [ns]
    first_provisional = {}

    def on_label(m: SkillLabel):
        if m.provisional:
            provisional[0] += 1
            if m.window_id not in first_provisional:
                first_provisional[m.window_id] = (
                    clock.now().nanoseconds,
                    time_to_ns(m.start),
                    time_to_ns(m.header.stamp),
                )
            return
        labels.append((time_to_ns(m.header.stamp), time_to_ns(m.end)))
        durations[m.window_id] = (time_to_ns(m.start), time_to_ns(m.end) - time_to_ns(m.start))

    def on_wrench(buf: bytes):
        arrivals[decode_wrench(buf)[0]] = clock.now().nanoseconds

    windows = {}  # window end stamp [ns] -> when it reached this process [ns]

    def on_window(buf: bytes):
        # The header stamp (= the window's last sample) is the first field of the CDR.
        windows[decode_stamp(buf)] = clock.now().nanoseconds

    node.create_subscription(SkillLabel, SKILL_LABELS, on_label, 100)
    node.create_subscription(WrenchStamped, WRENCH, on_wrench, 1000, raw=True)
    node.create_subscription(ContactWindow, CONTACT_WINDOWS, on_window, 10, raw=True)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    threading.Thread(target=ex.spin, daemon=True).start()

    launcher.start()
    viewer = {'messages': 0}
    if args.foxglove:
        threading.Thread(target=_view, args=(lines, lock, viewer), daemon=True).start()
    procs = {n: psutil.Process(p.pid) for n, p in launcher.procs.items()}
    cpu0 = {n: sum(p.cpu_times()[:2]) for n, p in procs.items()}
    wall0 = time.monotonic()
    cpu_last = dict(cpu0)
    cpu_first, wall_first = None, wall0  # at the first sample: the start-up left out
    stop = threading.Event()
    while not stop.is_set():
        done = launcher.exited()
        for n, p in procs.items():
            with contextlib.suppress(psutil.NoSuchProcess):
                cpu_last[n] = sum(p.cpu_times()[:2])
        if cpu_first is None and arrivals:
            cpu_first, wall_first = dict(cpu_last), time.monotonic()
        if done:
            break
        time.sleep(0.2)
    wall = time.monotonic() - wall0
    streaming = time.monotonic() - wall_first
    time.sleep(1.5)  # the last window's gap and label
    launcher.stop()
    ex.shutdown()
    node.destroy_node()
    ctx.try_shutdown()

    text = ''.join(lines)
    pub = re.search(r'published (\d+) samples', text)
    rec = re.search(r'received wrench=(\d+) pose=(\d+) gripper=(\d+)', text)
    late = re.search(r'fell behind real time (\d+) times, at most by ([\d.]+) ms', text)
    published = int(pub.group(1)) if pub else -1
    print(
        f'bench_graph: driver at {args.rate:g} Hz for {args.duration:g} s simulated, '
        f'{describe()}, {wall:.1f} s wall (incl. start-up), open_update_s '
        + ('of the parameter file' if open_update_s is None else f'{open_update_s:g}')
    )
    result: dict = {'cpu': {}, 'lost': -1, 'extra_p50': np.nan, 'extra_p99': np.nan}
    result['load'] = os.getloadavg()[0]
    result['provisional'] = provisional[0]
    print(f'  {"topic":10s} {"published":>10s} {"received":>10s} {"lost":>6s}')
    if rec:
        result['lost'] = 0
        for i, topic in enumerate(SENSOR_TOPICS):
            got = int(rec.group(i + 1))
            result['lost'] += published - got
            print(f'  {topic:10s} {published:10d} {got:10d} {published - got:6d}')
    else:
        print('  (segmenter report missing)')
    print(
        '  driver fell behind real time: '
        + (f'{late.group(1)} times, at most {late.group(2)} ms' if late else '?')
    )
    print('  CPU share (CPU s / wall s):')
    for n in procs:
        result['cpu'][n] = (cpu_last[n] - (cpu_first or cpu0)[n]) / streaming * 100
        print(
            f'    {n:10s} {(cpu_last[n] - cpu0[n]) / wall * 100:5.1f} %  (from the first sample '
            f'on: {result["cpu"][n]:5.1f} %)'
        )
    busy = re.search(r'callbacks took ([\d.]+) s, publishing windows ([\d.]+) s', text)
    if busy and rec and 'segmenter' in procs:
        n_msgs = sum(int(g) for g in rec.groups())
        cpu = cpu_last['segmenter'] - cpu0['segmenter']
        cb, pub_s = float(busy.group(1)), float(busy.group(2))
        print(
            f'  segmenter per message: {cpu / n_msgs * 1e6:.1f} us CPU, of which callbacks '
            f'{cb / n_msgs * 1e6:.1f} us wall (publishing windows {pub_s / n_msgs * 1e6:.1f} '
            f'us); executor and middleware about {(cpu - cb) / n_msgs * 1e6:.1f} us'
        )
    # A label's latency counts from when its window's last sample was published (seen
    # arriving here, like at the segmenter), so a driver behind real time does not
    # inflate it. On top of the gap: from the arrival of the first sample at least
    # gap_s after the last one, which is what lets the segmenter close the window.
    stamps = np.array(sorted(arrivals))
    total, extra, seg_stage, cls_stage = [], [], [], []
    for done_ns, end_ns in labels:
        if end_ns in arrivals:
            total.append(done_ns - arrivals[end_ns])
        i = np.searchsorted(stamps, end_ns + 250_000_000)
        if i < len(stamps):
            closed = arrivals[int(stamps[i])]
            extra.append(done_ns - closed)
            if end_ns in windows:
                seg_stage.append(windows[end_ns] - closed)
                cls_stage.append(done_ns - windows[end_ns])
    if labels and total and extra:
        tot, ext = np.asarray(total) * 1e-6, np.asarray(extra) * 1e-6
        result['extra_p50'], result['extra_p99'] = np.percentile(ext, [50, 99])
        print(
            f'  labels: {len(labels)} final ({provisional[0]} provisional); last sample -> '
            f'label: p50 {np.percentile(tot, 50):.1f} ms, '
            f'p99 {np.percentile(tot, 99):.1f} ms; on top of the 250 ms gap: '
            f'p50 {np.percentile(ext, 50):.1f} ms, p99 {np.percentile(ext, 99):.1f} ms, '
            f'max {ext.max():.1f} ms'
        )
        if seg_stage:
            a, b = np.asarray(seg_stage) * 1e-6, np.asarray(cls_stage) * 1e-6
            print(
                f'  of which: closing sample -> window here p50 {np.percentile(a, 50):.1f} / '
                f'max {a.max():.1f} ms; window here -> label computed p50 '
                f'{np.percentile(b, 50):.1f} / max {b.max():.1f} ms'
            )
        print(f'  this process received {len(arrivals)} wrench samples')
    else:
        print(f'  labels: {len(labels)} (no latency figures)')
    # The first provisional label of a contact, from the arrival here of its first sample
    # (as the segmenter sees it): the open update's cadence, then the classifier's reply.
    firsts = [
        done - arrivals[start] for done, start, _ in first_provisional.values() if start in arrivals
    ]
    if firsts:
        f = np.asarray(firsts) * 1e-6
        print(
            f'  first provisional label of {len(f)} contacts after its first sample: p50 '
            f'{np.percentile(f, 50):.1f} ms, p99 {np.percentile(f, 99):.1f} ms, max {f.max():.1f} '
            f'ms; within 300 ms: {np.mean(f <= 300) * 100:.1f} %'
        )
    # Which contacts of 0.3 s or more had one within 300 ms, among those that began once
    # the classifier's prefix model was ready (its first provisional label of the run).
    ready = min((done for done, _, _ in first_provisional.values()), default=None)
    # The same from the first sample's stamp to the label's own (when the classifier
    # computed it): no listener in between, but a driver behind real time adds to it.
    computed = [(made - start) * 1e-6 for _, start, made in first_provisional.values()]
    if computed:
        print(
            f'  first sample stamp -> first provisional label computed: p50 '
            f'{np.percentile(computed, 50):.1f} ms, max {max(computed):.1f} ms'
        )
    long = [
        w
        for w, (start, d) in durations.items()
        if d >= 300_000_000 and ready is not None and arrivals.get(start, 0) > ready
    ]
    if long:
        said = sum(
            w in first_provisional and first_provisional[w][0] - arrivals[durations[w][0]] <= 3e8
            for w in long
        )
        print(
            f'  contacts of 0.3 s or more begun once the prefix model was ready: {len(long)} of '
            f'{sum(d >= 3e8 for _, d in durations.values())}; with a provisional label within '
            f'300 ms: {said}'
        )
    if args.foxglove:
        print(f'  the Foxglove viewer received {viewer["messages"]} messages')
    errors = [ln for ln in text.splitlines() if 'ERROR' in ln or 'Traceback' in ln]
    for ln in errors[:10]:
        print('  ' + ln)
    return result


def _view(lines: list[str], lock, viewer: dict) -> None:
    """A Foxglove client: finds the bridge's port in its start-up line, subscribes to
    every channel and counts what comes, until the bridge goes."""
    import json

    from websockets.sync.client import connect

    port = None
    while port is None:
        with lock:
            found = [re.search(r'ws://127\.0\.0\.1:(\d+)', ln) for ln in lines]
        port = next((int(m.group(1)) for m in found if m), None)
        time.sleep(0.1)
    url = f'ws://127.0.0.1:{port}'
    with contextlib.suppress(Exception), connect(url, subprotocols=['foxglove.sdk.v1']) as ws:
        while True:
            frame = ws.recv()
            if isinstance(frame, str):
                m = json.loads(frame)
                if m.get('op') == 'advertise':
                    subs = [{'id': c['id'], 'channelId': c['id']} for c in m['channels']]
                    ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
            else:
                viewer['messages'] += 1


if __name__ == '__main__':
    sys.exit(main())
