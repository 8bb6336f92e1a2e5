"""The soak's harness (run by bench/bench_soak.py, and for 90 s by
tests/processes/test_soak.py): the live graph at 1 kHz under faults, for minutes;
nothing acknowledged is lost.

Runs the real supervised graph (`kroco launch --rate 1000`: kroco-driver, kroco-segmenter,
kroco-classifier as processes, restarts and heartbeat on) for `--minutes` and, at random
moments drawn from `--seed`, injects the faults a teaching session meets (issue 10, item 6):

- nan: a burst of wrench messages with NaN or infinite values, stamped on the live clock,
  published on the graph's own `wrench` topic beside the driver (this process's fault
  publisher; the segmenter must refuse each, with a rate-limited warning);
- jump: wrench messages far off the live clock: one to three stamped an hour or ten years
  ahead, or a short run (fewer than clock_confirm_samples) stamped seconds to minutes back:
  refused, the live stream goes on. The live stream's own jump comes with a kill of the
  driver (its restarted stream resumes seconds later on the clock, which the segmenter
  follows after confirmation, docs/robustness.md);
- kill: SIGKILL to one node (driver, segmenter or classifier, drawn at random), which the
  launcher must restart (only in the first half of the run, so the second half measures
  memory on the same processes);
- bag: `kroco bag play bags/teaching_session --topics wrench pose gripper` into the
  running graph (a recording from another clock beside the live driver);
- corrections: a burst of 5-40 corrections on `skill_corrections` for windows labelled
  recently, each waited for on `skill_correction_receipts` (receipted = acknowledged);
- burst: 100-400 windows published without pause on `contact_windows` (what a replay at
  speed or a segmenter catching up sends, issue 20): each must be labelled, or counted
  as dropped in the classifier's final report;
- damage: one stored correction's features overwritten in the store on disk (a damaged
  row, issue 20): the row stays in the store, the classifier reports it and goes on
  retraining on the others.

Memory is measured in the steady state: the classifier keeps the last window_cache_size
windows for corrections (default 200, about 70 MB of 1 kHz windows), which at the five
to ten windows a minute of this graph fill only after 20-40 minutes, so a 30-minute run
would measure the cache filling, not a leak. The soak sets it to `--window-cache` (50,
full within the first quarter) in a copy of config/kroco.yaml; every other parameter is
the shipped one.

At the end the graph is stopped with SIGINT (as Ctrl-C), the corrections store is opened
and every correction whose receipt said `stored` must be in it. Reported: samples
published (counted by this process's own `wrench` subscriber: the live driver's, the
injected ones and the bag's) and segmented (the segmenter's closing reports: a run ended
by SIGKILL reports nothing), windows, labels, corrections sent / receipted / in the store,
restarts, peak resident memory (RSS, psutil, every 2 s) per node, and RSS growth over
the second half of the run per node: the median over the last quarter of the second half
against the median over its first quarter (of the process alive at the end). It must end with every stored receipt in the
store, RSS growth under 10 % for every node, launcher exit 0 and no traceback; exit 1
otherwise. Asserts nothing about time.

    .venv/bin/python bench/bench_soak.py [--minutes 30] [--seed 0] [--json out.json]
"""

from __future__ import annotations

import contextlib
import math
import os
import random
import signal
import statistics
import struct
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT / 'bags' / 'teaching_session'
BIN = Path(sys.executable).parent
NODES = ('driver', 'segmenter', 'classifier')
KINDS = ('nan', 'jump', 'kill', 'bag', 'corrections', 'burst', 'damage')
#: Window ids of the burst fault: far from the segmenter's (a tenth-of-a-second clock).
BURST_ID0 = 0xF000_0000
RSS_PERIOD_S = 2.0
MAX_RSS_GROWTH = 0.10


@dataclass
class SoakResult:
    seconds: float = 0.0  # planned
    wall_s: float = 0.0  # from the graph's first label to the stop
    seed: int = 0
    rate_hz: float = 1000.0
    faults: dict[str, int] = field(default_factory=dict)
    wrench_received: int = 0  # by this process, every source
    injected_nan: int = 0
    injected_jump: int = 0
    bag_wrench: int = 0  # wrench messages of completed replays
    bag_replays: int = 0
    bag_failed: int = 0
    segmenter_reports: list[dict] = field(default_factory=list)
    driver_reports: list[int] = field(default_factory=list)
    windows: int = 0
    window_samples: int = 0
    labels: int = 0
    labels_bad_probabilities: int = 0
    labels_during_bag: int = 0  # of the live stream, while a bag was playing
    bag_windows_labelled: int = 0  # a label for a window on the bag's clock: must be 0
    corrections_sent: int = 0
    receipts: int = 0
    receipts_stored: int = 0
    receipts_refused: int = 0
    stored_in_store: int = 0
    receipted_missing: int = 0  # receipted as stored but not in the store: must be 0
    burst_windows: int = 0  # published by the burst fault
    burst_labelled: int = 0  # of them
    burst_unaccounted: int = 0  # neither labelled nor counted dropped, no restart: must be 0
    classifier_dropped: int = 0  # the classifier's final report
    damaged_rows: int = 0  # overwritten by the damage fault
    damage_reports: int = 0  # the classifier's warnings naming damaged rows
    restarts: dict[str, int] = field(default_factory=dict)
    hangs: int = 0
    kills: dict[str, int] = field(default_factory=dict)
    peak_rss_mb: dict[str, float] = field(default_factory=dict)
    rss_growth: dict[str, float] = field(default_factory=dict)  # fraction, second half
    rss_half_mb: dict[str, tuple] = field(default_factory=dict)  # (start, end) medians
    launch_exit: int | None = None
    tracebacks: int = 0
    first_traceback: str = ''
    clock_warnings: int = 0
    nan_warnings: int = 0
    load: list[float] = field(default_factory=list)  # 1-min load average, sampled
    failures: list[str] = field(default_factory=list)


def window_header(buf: bytes) -> tuple[int, int]:
    """A raw kroco_msgs/ContactWindow (XCDR1 little endian): (id, number of samples),
    without deserialising its arrays (a 10 s window at 1 kHz is 1.2 MB)."""
    n = struct.unpack_from('<I', buf, 12)[0]  # frame_id length, after the stamp
    o = 16 + n
    o += -o % 4
    wid = struct.unpack_from('<I', buf, o)[0]
    o += 4 + 16  # id, start, end
    return wid, struct.unpack_from('<I', buf, o)[0]


def params_file(workdir: Path, window_cache: int) -> Path:
    """config/kroco.yaml with the classifier's window cache set (see the module doc)."""
    import yaml

    params = yaml.safe_load((ROOT / 'config' / 'kroco.yaml').read_text())
    params['kroco_classifier']['ros__parameters']['window_cache_size'] = int(window_cache)
    path = workdir / 'kroco.yaml'
    path.write_text(yaml.safe_dump(params))
    return path


class Graph:
    """`kroco launch` as a process in its own group, its output collected with times."""

    def __init__(
        self, env: dict[str, str], rate_hz: float, seed: int, log=None, params: Path | None = None
    ):
        more = ['--params-file', str(params)] if params is not None else []
        self.proc = subprocess.Popen(
            [str(BIN / 'kroco'), 'launch', '--rate', f'{rate_hz:g}', '--seed', str(seed), *more],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
            start_new_session=True,  # its own process group, as in a terminal
        )
        self.lines: list[tuple[float, str]] = []
        self.log = log
        self._t = threading.Thread(target=self._pump, daemon=True)
        self._t.start()

    def _pump(self) -> None:
        for line in self.proc.stdout:
            self.lines.append((time.monotonic(), line.rstrip('\n')))
            if self.log is not None:
                self.log.write(line)

    def text(self, since: float = 0.0) -> list[str]:
        return [ln for t, ln in list(self.lines) if t >= since]

    def count(self, needle: str, since: float = 0.0) -> int:
        return sum(needle in ln for ln in self.text(since))

    def node(self, name: str):
        """The node's current process (psutil), or None while it is being restarted."""
        import psutil

        exe = f'kroco-{name}'
        with contextlib.suppress(psutil.NoSuchProcess):
            for p in psutil.Process(self.proc.pid).children(recursive=True):
                with contextlib.suppress(psutil.NoSuchProcess):
                    if p.status() != psutil.STATUS_ZOMBIE and any(
                        a.endswith(exe) for a in p.cmdline()[:2]
                    ):
                        return p
        return None

    def stop(self, timeout_s: float = 90.0) -> int:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
        try:
            code = self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGKILL)
            code = self.proc.wait()
        self._t.join(timeout=5)
        return code


def wait_for(cond, timeout_s: float, poll_s: float = 0.1) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(poll_s)
    return bool(cond())


class Probe:
    """This process's node: counts the graph's traffic, publishes faults and corrections."""

    def __init__(self):
        import rclpy
        from geometry_msgs.msg import WrenchStamped

        from kroco_msgs.msg import (
            ContactWindow,
            SkillCorrection,
            SkillCorrectionReceipt,
            SkillLabel,
        )
        from kroco_ros.messages.qos import ALL_KEPT, BURST_QOS, sensor_qos
        from kroco_ros.nodes.runner import SpinThread

        self.spin = SpinThread()
        self.node = rclpy.create_node('kroco_soak', context=self.spin.context)
        self.lock = threading.Lock()
        self.wrench = 0
        self.windows: dict[int, int] = {}  # window id -> samples
        self.labels: list = []  # (monotonic, SkillLabel)
        self.receipts: dict[tuple[int, int], object] = {}  # (window id, stamp ns) -> receipt
        n = self.node
        n.create_subscription(
            WrenchStamped, 'wrench', self._on_wrench, sensor_qos('reliable'), raw=True
        )
        n.create_subscription(
            ContactWindow, 'contact_windows', self._on_window, BURST_QOS, raw=True
        )
        n.create_subscription(SkillLabel, 'skill_labels', self._on_label, BURST_QOS)
        n.create_subscription(
            SkillCorrectionReceipt, 'skill_correction_receipts', self._on_receipt, ALL_KEPT
        )
        self.fault_pub = n.create_publisher(WrenchStamped, 'wrench', sensor_qos('reliable'))
        self.correction_pub = n.create_publisher(SkillCorrection, 'skill_corrections', ALL_KEPT)
        self.window_pub = n.create_publisher(ContactWindow, 'contact_windows', BURST_QOS)
        self._msgs = (WrenchStamped, SkillCorrection)
        self.spin.start(n)

    def _on_wrench(self, buf: bytes) -> None:
        self.wrench += 1

    def _on_window(self, buf: bytes) -> None:
        with contextlib.suppress(struct.error):
            wid, n = window_header(buf)
            with self.lock:
                self.windows[wid] = n

    def _on_label(self, m) -> None:
        with self.lock:
            self.labels.append((time.monotonic(), m))

    def _on_receipt(self, r) -> None:
        key = (r.window_id, r.correction_stamp.sec * 1_000_000_000 + r.correction_stamp.nanosec)
        with self.lock:
            self.receipts[key] = r

    def now_ns(self) -> int:
        return self.node.get_clock().now().nanoseconds

    def publish_wrenches(self, stamps_ns: list[int], values: list[tuple]) -> None:
        from kroco_ros.messages.convert import ns_to_time

        for stamp, (f, m) in zip(stamps_ns, values):
            w = self._msgs[0]()
            w.header.stamp = ns_to_time(stamp)
            w.header.frame_id = 'base'
            w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = f
            w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = m
            self.fault_pub.publish(w)

    def correct(self, window_id: int, skill: str, stamp_ns: int) -> None:
        from kroco_ros.messages.convert import ns_to_time

        msg = self._msgs[1](window_id=window_id, skill=skill)
        msg.header.stamp = ns_to_time(stamp_ns)
        self.correction_pub.publish(msg)

    def publish_windows(self, msgs) -> None:
        for m in msgs:
            self.window_pub.publish(m)

    def close(self) -> None:
        self.spin.close()


class Memory:
    """RSS of the launcher and of each node's current process, every RSS_PERIOD_S."""

    def __init__(self, graph: Graph):
        self.graph = graph
        self.samples: dict[str, list[tuple[float, int, int]]] = {}  # name -> (t, pid, rss)
        self.load: list[float] = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        import psutil

        launcher = psutil.Process(self.graph.proc.pid)
        while not self._stop.wait(RSS_PERIOD_S):
            now = time.monotonic()
            procs = {'launch': launcher, **{n: self.graph.node(n) for n in NODES}}
            for name, p in procs.items():
                if p is None:
                    continue
                with contextlib.suppress(psutil.NoSuchProcess, psutil.AccessDenied):
                    self.samples.setdefault(name, []).append((now, p.pid, p.memory_info().rss))
            self.load.append(os.getloadavg()[0])

    def close(self) -> None:
        self._stop.set()
        self._t.join(timeout=5)

    def peak_mb(self) -> dict[str, float]:
        return {n: max(r for _, _, r in s) / 2**20 for n, s in self.samples.items()}

    def growth(self, half: float) -> tuple[dict[str, float], dict[str, tuple]]:
        """Per node: RSS growth of the process alive at the end over the second half."""
        growth, ends = {}, {}
        for name, s in self.samples.items():
            last_pid = s[-1][1]
            mine = [r for t, pid, r in s if pid == last_pid and t >= half]
            q = len(mine) // 4
            if q < 3:
                continue  # too few samples: growth not measured
            a, b = statistics.median(mine[:q]), statistics.median(mine[-q:])
            growth[name] = (b - a) / a
            ends[name] = (round(a / 2**20, 1), round(b / 2**20, 1))
        return growth, ends


class Soak:
    def __init__(
        self,
        seconds: float,
        seed: int,
        workdir: Path,
        rate_hz: float = 1000.0,
        fault_every_s: float = 20.0,
        window_cache: int = 50,
        log=None,
        say=print,
    ):
        self.seconds = seconds
        self.rng = random.Random(seed)
        self.workdir = workdir
        self.fault_every_s = fault_every_s
        self.say = say
        self.r = SoakResult(seconds=seconds, seed=seed, rate_hz=rate_hz)
        self.env = dict(os.environ)
        self.env.update(
            ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
            PYTHONUNBUFFERED='1',
            XDG_DATA_HOME=str(workdir / 'xdg'),  # the corrections store of this run
        )
        self.log = log
        self.rate_hz = rate_hz
        self.window_cache = window_cache
        self.bag_proc: subprocess.Popen | None = None
        self.bag_started = 0.0
        self.bag_intervals: list[tuple[float, float]] = []
        self.sent: list[tuple[int, int]] = []
        self._stamp_seq = 0
        self.bursts: list[tuple[list[int], int | None]] = []  # (ids, classifier pid)
        self._burst_seq = 0

    # -- faults ---------------------------------------------------------------------------
    def fault_nan(self) -> None:
        n = self.rng.randint(5, 200)
        now = self.probe.now_ns()
        bad = (math.nan, math.inf, -math.inf)
        values = []
        for _ in range(n):
            f = [self.rng.uniform(-5, 5) for _ in range(3)]
            m = [self.rng.uniform(-0.5, 0.5) for _ in range(3)]
            (f if self.rng.random() < 0.5 else m)[self.rng.randrange(3)] = self.rng.choice(bad)
            values.append((tuple(f), tuple(m)))
        self.probe.publish_wrenches([now + k * 1_000_000 for k in range(n)], values)
        self.r.injected_nan += n

    def fault_jump(self) -> None:
        now = self.probe.now_ns()
        zero = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        if self.rng.random() < 0.5:  # isolated samples far ahead
            ahead = self.rng.choice((3600.0, 10 * 365.25 * 86400.0))
            n = self.rng.randint(1, 3)
            stamps = [now + round(ahead * 1e9) + k * 1_000_000 for k in range(n)]
        else:  # a short run back in time: fewer than clock_confirm_samples (20)
            back = self.rng.uniform(5.0, 300.0)
            n = self.rng.randint(1, 15)
            stamps = [now - round(back * 1e9) + k * 1_000_000 for k in range(n)]
        self.probe.publish_wrenches(stamps, [zero] * n)
        self.r.injected_jump += n

    def fault_kill(self) -> None:
        name = self.rng.choice(NODES)
        p = self.graph.node(name)
        if p is None:
            return  # being restarted already
        before = self.graph.count(f'{name} exited with')
        with contextlib.suppress(Exception):
            p.kill()
        self.r.kills[name] = self.r.kills.get(name, 0) + 1
        # The launcher says so and starts it again (back-off at most a few seconds).
        wait_for(lambda: self.graph.count(f'{name} exited with') > before, 60)
        wait_for(lambda: (q := self.graph.node(name)) is not None and q.pid != p.pid, 120)

    def fault_bag(self) -> None:
        if self.bag_proc is not None:
            return  # one replay at a time
        self.bag_proc = subprocess.Popen(
            [
                str(BIN / 'kroco'),
                'bag',
                'play',
                str(BAG),
                '--topics',
                'wrench',
                'pose',
                'gripper',
                '--wait',
                '10',
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=self.env,
        )
        self.bag_started = time.monotonic()

    def poll_bag(self, wait: bool = False) -> None:
        p = self.bag_proc
        if p is None or (p.poll() is None and not wait):
            return
        out = p.communicate()[0]
        self.bag_intervals.append((self.bag_started, time.monotonic()))
        if p.returncode == 0 and 'published' in out:
            self.r.bag_replays += 1
            self.r.bag_wrench += self.bag_wrench_count
        else:
            self.r.bag_failed += 1
            self.say(f'bag replay failed ({p.returncode}): {out[-500:]}')
        self.bag_proc = None

    def fault_corrections(self) -> None:
        from kroco_ros.core.skills import SKILLS

        with self.probe.lock:
            recent = [m.window_id for _, m in self.probe.labels[-100:]]
        if not recent:
            return
        n = self.rng.randint(5, 40)
        batch = []
        for _ in range(n):
            self._stamp_seq += 1
            key = (self.rng.choice(recent), self.probe.now_ns() + self._stamp_seq)
            self.probe.correct(key[0], self.rng.choice(SKILLS), key[1])
            batch.append(key)
        self.sent += batch
        self.r.corrections_sent += n
        # Wait for the receipts (a classifier killed meanwhile never answers some).
        wait_for(lambda: all(k in self.probe.receipts for k in batch), 60)

    def fault_burst(self) -> None:
        import numpy as np

        from kroco_ros.messages.convert import window_to_msg
        from support.windows import synthetic_window

        n = self.rng.randint(100, 400)
        rng = np.random.default_rng(self.rng.randrange(2**32))
        ids, msgs = [], []
        for _ in range(n):
            ids.append(BURST_ID0 + self._burst_seq)
            w = synthetic_window(self.rng.choice(('press', 'press_and_slide')), rng, dur=0.5)
            msgs.append(window_to_msg(w, ids[-1], 'base'))
            self._burst_seq += 1
        p = self.graph.node('classifier')
        self.probe.publish_windows(msgs)
        self.r.burst_windows += n
        # Labelled in a few seconds; counted only if the same classifier stayed up.
        want = set(ids)
        wait_for(lambda: want <= self._labelled_ids(), 60)
        q = self.graph.node('classifier')
        same = p is not None and q is not None and p.pid == q.pid
        self.bursts.append((ids, p.pid if same else None))

    def _labelled_ids(self) -> set[int]:
        with self.probe.lock:
            return {m.window_id for _, m in self.probe.labels}

    def fault_damage(self) -> None:
        import sqlite3

        from kroco_ros.core.recognition.corrections import default_store_path

        path = default_store_path(self.env)
        if not path.exists():
            return
        # Another process writing the file under the running classifier (WAL: allowed),
        # as a disk or a hand would damage it.
        db = sqlite3.connect(path, timeout=30)
        try:
            ids = [r[0] for r in db.execute('SELECT id FROM corrections')]
            if not ids:
                return
            db.execute(
                'UPDATE corrections SET features=? WHERE id=?',
                (b'damaged by the soak', self.rng.choice(ids)),
            )
            db.commit()
            self.r.damaged_rows += 1
        finally:
            db.close()

    # -- the run --------------------------------------------------------------------------
    def run(self) -> SoakResult:
        from kroco_ros.bags.reader import BagReader

        self.bag_wrench_count = sum(
            t.count for t in BagReader(BAG).info.topics if t.name == '/wrench'
        )
        self.probe = Probe()
        params = params_file(self.workdir, self.window_cache)
        self.graph = Graph(self.env, self.rate_hz, self.r.seed, log=self.log, params=params)
        self.memory = None
        try:
            self._run()
        finally:
            if self.bag_proc is not None:
                self.bag_proc.kill()
                self.poll_bag(wait=True)
            if self.memory is not None:
                self.memory.close()
            self.r.launch_exit = self.graph.stop()
            time.sleep(1.0)  # the last receipts in flight
            self.probe.close()
        self._collect()
        return self.r

    def _run(self) -> None:
        # The graph is up once its first label comes (PyBullet and the model load first).
        if not wait_for(lambda: self.probe.labels, 300, 0.5):
            self.r.failures.append('no label within 300 s of the start')
            return
        self.memory = Memory(self.graph)
        t0 = time.monotonic()
        self.t0, self.half = t0, t0 + self.seconds / 2
        end = t0 + self.seconds
        # Every kind once (the kill first, see the module doc), then at random: a short run
        # sees each.
        plan = [k for k in KINDS if k not in ('kill', 'damage')]
        self.rng.shuffle(plan)
        plan.insert(0, 'kill')
        plan.append('damage')  # after the corrections: a row to damage
        self.say(f'soak: {self.seconds:g} s, seed {self.r.seed}, graph up; faults: {plan} ...')
        next_at = t0 + self.rng.uniform(0.5, 1.0) * self.fault_every_s / 2
        while time.monotonic() < end:
            self.poll_bag()
            if time.monotonic() < next_at:
                time.sleep(0.2)
                continue
            kind = plan.pop(0) if plan else self.rng.choice(KINDS)
            if kind == 'kill' and time.monotonic() > t0 + 0.4 * self.seconds:
                kind = self.rng.choice(('nan', 'jump', 'corrections'))  # memory: see doc
            if kind == 'bag' and self.bag_proc is not None:
                kind = 'corrections'
            getattr(self, f'fault_{kind}')()
            self.r.faults[kind] = self.r.faults.get(kind, 0) + 1
            self.say(
                f'  {time.monotonic() - t0:7.1f} s  {kind:11s} labels {len(self.probe.labels)}'
                f', receipts {len(self.probe.receipts)}/{len(self.sent)}'
            )
            next_at = time.monotonic() + self.rng.uniform(0.5, 1.5) * self.fault_every_s
        self.poll_bag(wait=True)  # a replay still running finishes first
        # Corrections still unanswered get a last chance before the stop.
        wait_for(lambda: all(k in self.probe.receipts for k in self.sent), 30)
        self.r.wall_s = time.monotonic() - t0
        self.r.rss_growth, self.r.rss_half_mb = self.memory.growth(self.half)
        self.r.peak_rss_mb = {k: round(v, 1) for k, v in self.memory.peak_mb().items()}
        self.r.load = [round(x, 2) for x in self.memory.load]

    def _collect(self) -> None:
        import re

        from kroco_ros.core.recognition.corrections import CorrectionStore, default_store_path
        from kroco_ros.messages.convert import time_to_ns

        r, probe = self.r, self.probe
        r.wrench_received = probe.wrench
        r.windows = len(probe.windows)
        r.window_samples = sum(probe.windows.values())
        r.labels = len(probe.labels)
        bag_lo = bag_hi = None
        with contextlib.suppress(Exception):
            from kroco_ros.bags.reader import BagReader

            info = BagReader(BAG).info
            bag_lo, bag_hi = info.start_ns, info.end_ns
        for t, m in probe.labels:
            p = list(m.probabilities)
            if not (all(math.isfinite(x) for x in p) and abs(sum(p) - 1.0) < 1e-3):
                r.labels_bad_probabilities += 1
            end_ns = time_to_ns(m.end)
            if bag_lo is not None and bag_lo - 5e9 <= end_ns <= bag_hi + 5e9:
                r.bag_windows_labelled += 1
            elif any(a <= t <= b for a, b in self.bag_intervals):
                r.labels_during_bag += 1
        r.receipts = sum(k in probe.receipts for k in self.sent)
        stored = {k for k in self.sent if k in probe.receipts and probe.receipts[k].stored}
        r.receipts_stored = len(stored)
        r.receipts_refused = r.receipts - r.receipts_stored
        path = default_store_path(self.env)  # the graph's own environment
        found: set[tuple[int, int]] = set()
        if path.exists():
            store = CorrectionStore(path)
            try:
                found = {(c.window_id, c.stamp_ns) for c in store.corrections(with_windows=False)}
            finally:
                store.close()
            import sqlite3  # a damaged row is still in the store, kept as it was

            db = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
            try:
                found |= set(db.execute('SELECT window_id, stamp_ns FROM corrections'))
            finally:
                db.close()
        r.stored_in_store = len(found & set(self.sent))
        r.receipted_missing = len(stored - found)
        text = self.graph.text()
        for ln in text:
            m = re.search(
                r'received wrench=(\d+) pose=(\d+) gripper=(\d+); segmented (\d+) samples, '
                r'dropped (\d+), published (\d+) windows',
                ln,
            )
            if m:
                keys = ('wrench', 'pose', 'gripper', 'segmented', 'dropped', 'windows')
                r.segmenter_reports.append(dict(zip(keys, map(int, m.groups()))))
            m = re.search(r'published (\d+) samples on wrench', ln)
            if m:
                r.driver_reports.append(int(m.group(1)))
            m = re.search(r'\[kroco\] (\w+) exited with (-?\d+); restarting', ln)
            if m:
                r.restarts[m.group(1)] = r.restarts.get(m.group(1), 0) + 1
        for ln in text:
            m = re.search(r'labelled \d+ windows, dropped (\d+) \(the inbox was full\)', ln)
            if m:
                r.classifier_dropped += int(m.group(1))
        r.damage_reports = sum('stored correction' in ln and 'cannot be read' in ln for ln in text)
        labelled = self._labelled_ids()
        for ids, pid in self.bursts:
            got = sum(i in labelled for i in ids)
            r.burst_labelled += got
            if pid is not None:  # the same classifier all through: each one accounted for
                r.burst_unaccounted += len(ids) - got
        r.burst_unaccounted = max(0, r.burst_unaccounted - r.classifier_dropped)
        r.hangs = sum('has not answered its heartbeat' in ln for ln in text)
        r.tracebacks = sum('Traceback' in ln for ln in text)
        first = next((i for i, ln in enumerate(text) if 'Traceback' in ln), None)
        if first is not None:  # the first one whole, so a failure says where
            r.first_traceback = ''.join(text[first : first + 30])
        r.clock_warnings = sum('WARN' in ln and 'refused: an isolated jump' in ln for ln in text)
        r.nan_warnings = sum('WARN' in ln and 'NaN' in ln for ln in text)
        r.failures += check(r)


def check(r: SoakResult) -> list[str]:
    """The soak's properties (issue 10, item 6); each failure as one line."""
    bad = []
    if r.receipted_missing:
        bad.append(f'{r.receipted_missing} receipted corrections are not in the store')
    for name, g in r.rss_growth.items():
        if not g < MAX_RSS_GROWTH:
            bad.append(f'{name}: RSS grew {g * 100:.1f} % over the second half')
    if r.launch_exit != 0:
        bad.append(f'kroco launch exited with {r.launch_exit}')
    if r.tracebacks:
        bad.append(
            f'{r.tracebacks} tracebacks in the graph output; the first:\n{r.first_traceback}'
        )
    if r.labels_bad_probabilities:
        bad.append(f'{r.labels_bad_probabilities} labels with probabilities not summing to 1')
    if r.burst_unaccounted:
        bad.append(f'{r.burst_unaccounted} burst windows neither labelled nor counted as dropped')
    if r.bag_windows_labelled:
        bad.append(f'{r.bag_windows_labelled} windows of the replayed bag were labelled')
    for name, k in r.kills.items():
        if r.restarts.get(name, 0) < k:
            bad.append(f'{name} killed {k} times, restarted {r.restarts.get(name, 0)}')
    return bad


def report(r: SoakResult) -> str:
    seg = r.segmenter_reports
    lines = [
        f'bench_soak: {r.wall_s / 60:.1f} min of the live graph at {r.rate_hz:g} Hz '
        f'(seed {r.seed}), {os.cpu_count()} cores; 1-min load '
        + (
            f'median {statistics.median(r.load):.1f}, max {max(r.load):.1f}'
            if r.load
            else 'not sampled'
        ),
        f'  faults: {", ".join(f"{k} {v}" for k, v in sorted(r.faults.items()))}; '
        f'kills {", ".join(f"{k} {v}" for k, v in sorted(r.kills.items())) or "none"}',
        f'  wrench messages received here: {r.wrench_received} (injected NaN {r.injected_nan}, '
        f'off-clock {r.injected_jump}, bag {r.bag_wrench} in {r.bag_replays} replays; '
        f'so the driver published about '
        f'{r.wrench_received - r.injected_nan - r.injected_jump - r.bag_wrench})',
        f'  driver closing reports (runs not killed): published {r.driver_reports}',
        '  segmenter closing reports (runs not killed): '
        + (
            '; '.join(
                f'segmented {s["segmented"]}, dropped {s["dropped"]}, {s["windows"]} windows'
                for s in seg
            )
            or 'none'
        ),
        f'  windows {r.windows} ({r.window_samples} samples in them), labels {r.labels} '
        f'({r.labels_during_bag} while a bag played, {r.bag_windows_labelled} of the bag, '
        f'{r.labels_bad_probabilities} with bad probabilities)',
        f'  corrections: sent {r.corrections_sent}, receipted {r.receipts} '
        f'({r.receipts_stored} stored, {r.receipts_refused} refused), in the store '
        f'{r.stored_in_store}; receipted as stored but missing: {r.receipted_missing}',
        f'  bursts: {r.burst_windows} windows sent, {r.burst_labelled} labelled, '
        f'{r.classifier_dropped} reported dropped, {r.burst_unaccounted} unaccounted; '
        f'damaged rows {r.damaged_rows}, reported {r.damage_reports} times',
        f'  restarts: {", ".join(f"{k} {v}" for k, v in sorted(r.restarts.items())) or "none"}'
        f' (heartbeat hangs {r.hangs}); warnings: clock {r.clock_warnings}, NaN {r.nan_warnings}'
        f'; tracebacks {r.tracebacks}; kroco launch exit {r.launch_exit}',
        '  peak RSS [MB]: ' + ', '.join(f'{k} {v:.0f}' for k, v in sorted(r.peak_rss_mb.items())),
        '  RSS over the second half [MB]: '
        + (
            ', '.join(
                f'{k} {a:.0f} -> {b:.0f} ({r.rss_growth[k] * 100:+.1f} %)'
                for k, (a, b) in sorted(r.rss_half_mb.items())
            )
            or 'not measured (run too short)'
        ),
        '  ' + ('PASS' if not r.failures else 'FAIL: ' + '; '.join(r.failures)),
    ]
    return '\n'.join(lines)
