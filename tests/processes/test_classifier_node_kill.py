"""Restart loses nothing, against the real node: the `kroco-classifier` executable runs as
its own process on this test's ROS domain, labels contact windows and takes corrections
over the topics (as from `kroco correct` or `kroco console`), and is SIGKILLed at random
moments while corrections stream in, while it retrains and while it saves the retrained
model. After each kill: every correction it published a stored receipt for is in the
store, the store opens without a warning, the saved model loads, and after the restart
no temporary file is left and the model version is not below any it had announced.

tests/processes/test_classifier_kill.py does the same against the core classifier alone (more
kills, in less time); this one checks that the node's own adapter (callbacks, publisher,
start-up) adds no way to lose a receipted correction."""

from __future__ import annotations

import re
import signal
import subprocess
import threading
import time
import warnings
from pathlib import Path

import pytest

pytest.importorskip('rclpy')

from conftest import ros_env
from kroco_msgs.msg import ContactWindow, SkillCorrection, SkillCorrectionReceipt, SkillLabel
from kroco_ros.core.recognition.corrections import CorrectionStore
from kroco_ros.core.recognition.model import SkillModel
from kroco_ros.messages.convert import window_to_msg
from kroco_ros.messages.qos import ALL_KEPT
from support.killutil import kill_setup
from support.processes import executable
from support.rosutil import spin_until
from support.windows import synthetic_window

pytestmark = pytest.mark.slow
CLASSIFIER = executable('kroco-classifier')
KINDS = ('press', 'press_and_slide', 'contour')
ROUNDS = 5
WINDOWS_PER_ROUND = 6


class _Node:
    """The classifier process, its output lines read as they come."""

    def __init__(self, model_path: Path, store_dir: Path):
        self.proc = subprocess.Popen(
            [
                CLASSIFIER,
                '--ros-args',
                '-p',
                f'model_path:={model_path}',
                '-p',
                f'corrections_path:={store_dir / "corrections.sqlite"}',
                '-p',
                'window_cache_size:=100',
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=ros_env(RCUTILS_LOGGING_BUFFERED_STREAM='0'),
        )
        self.lines: list[str] = []
        self.retrained = threading.Event()
        self.versions: list[int] = []  # every 'retrained ...: model version V' it logged
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line)
            m = re.search(r'retrained on \d+ corrections: model version (\d+)', line)
            if m:
                self.versions.append(int(m.group(1)))
                self.retrained.set()

    def kill(self) -> None:
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(30)
        assert self.proc.returncode == -signal.SIGKILL, ''.join(self.lines[-20:])


class _Peer:
    """The test's side of the topics: sends windows and corrections, keeps what comes back.

    It is one DDS participant that outlives every classifier it talks to, as a segmenter
    or a console does. With Fast DDS 2.14 such a participant can stay deaf to a process
    restarted after a SIGKILL (the launcher's Heartbeat doc has the cause): here the
    sixth start of the classifier never got a window in 8 of 78 runs, while a new
    participant heard it within 3 s. A label that has not come in `RENEW_AFTER_S` is
    therefore asked for again by a new participant (`renew`), which keeps everything
    received so far; the store's promises, which this test is about, are untouched."""

    RENEW_AFTER_S = 20.0

    def __init__(self):
        self.labels: dict[int, SkillLabel] = {}
        self.receipts: dict[int, SkillCorrectionReceipt] = {}  # stamp -> stored receipt
        self.answered: set[int] = set()  # stamps with any receipt
        self.renewals = 0
        self._join()

    def _join(self) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('kill_test_peer', context=self.context)
        self.node.create_subscription(SkillLabel, 'skill_labels', self._on_label, 100)
        self.node.create_subscription(
            SkillCorrectionReceipt, 'skill_correction_receipts', self._on_receipt, ALL_KEPT
        )
        self.windows = self.node.create_publisher(ContactWindow, 'contact_windows', 100)
        self.corrections = self.node.create_publisher(
            SkillCorrection, 'skill_corrections', ALL_KEPT
        )
        self.ex = SingleThreadedExecutor(context=self.context)
        self.ex.add_node(self.node)

    def renew(self) -> None:
        """A new participant in place of this one, with everything received so far."""
        self.close()
        self.renewals += 1
        self._join()

    def _on_label(self, m: SkillLabel) -> None:
        self.labels[m.window_id] = m

    def _on_receipt(self, m: SkillCorrectionReceipt) -> None:
        stamp = m.correction_stamp.sec * 1_000_000_000 + m.correction_stamp.nanosec
        self.answered.add(stamp)
        if m.stored:
            self.receipts[stamp] = m

    def spin(self, seconds: float) -> None:
        spin_until(self.ex, lambda: False, seconds)

    def label(self, node: _Node, msg: ContactWindow, timeout: float = 120.0) -> SkillLabel:
        """Publish a window until it is labelled (a window sent before the new process's
        subscription matched is lost; a publisher cannot tell the killed classifier's
        lingering endpoint from the new one), from a new participant after
        `RENEW_AFTER_S` without a label (see the class doc)."""
        start = time.monotonic()
        renew_at = start + self.RENEW_AFTER_S
        while msg.id not in self.labels:
            assert node.proc.poll() is None, ''.join(node.lines[-20:])
            now = time.monotonic()
            assert now < start + timeout, (
                f'window {msg.id} was never labelled ({self.renewals} new participants so '
                'far); the node said:\n' + ''.join(node.lines[-30:])
            )
            if now > renew_at:
                self.renew()
                renew_at = now + self.RENEW_AFTER_S
            self.windows.publish(msg)
            spin_until(self.ex, lambda: msg.id in self.labels, 1.0)
        return self.labels[msg.id]

    def correct(self, window_id: int, skill: str, sec: int, nanosec: int) -> SkillCorrection:
        c = SkillCorrection()
        c.window_id, c.skill = window_id, skill
        c.header.stamp.sec, c.header.stamp.nanosec = sec, nanosec
        self.corrections.publish(c)
        return c

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        if self.context.ok():
            self.context.shutdown()


def _stream_until_kill_point(peer, node, how, n_before, pool, rnd, rng) -> None:
    """Corrections of the windows in `pool` (skills at random: corrections, acceptances,
    contradictions), three in flight, until the kill point `how` is reached."""
    sent = []
    start = len(peer.receipts)

    def send():
        c = peer.correct(
            pool[int(rng.integers(len(pool)))], KINDS[int(rng.integers(3))], rnd, len(sent)
        )
        sent.append(c)

    for _ in range(3):
        send()
    node.retrained.clear()
    deadline = time.monotonic() + 120
    while True:
        assert time.monotonic() < deadline, f'no kill point ({how}) reached'
        assert node.proc.poll() is None, ''.join(node.lines[-20:])
        before = len(peer.answered)
        spin_until(peer.ex, lambda n=before: len(peer.answered) > n, 1.0)
        if len(peer.answered) == before:  # sent before the subscription matched: again
            for c in sent[-3:]:
                peer.corrections.publish(c)
        for _ in range(len(peer.answered) - before):
            send()
        stored = len(peer.receipts) - start
        if how == 'saving' and node.retrained.is_set():
            return  # a retraining was just announced: its model save is under way
        if how != 'saving' and stored >= n_before:
            if how == 'retraining':
                send()  # stored in a moment, and a retraining starts at once
            return


def test_sigkill_of_the_node_process_loses_no_receipted_correction(tmp_path):
    # 200 windows, so that a retraining takes long enough (tens of ms) to be killed in.
    setup = kill_setup(tmp_path, pairs=100)
    rng, model_path, store_dir, kill_rng = (
        setup.rng,
        setup.model_path,
        setup.store_dir,
        setup.kill_rng,
    )
    peer = _Peer()
    delays = {'receipts': 0.05, 'retraining': 0.03, 'saving': 0.01}  # at most [s]
    highest_version = 0
    kills = dict.fromkeys(delays, 0)
    previous: list[int] = []
    left: set[Path] = set()  # temporary files the last kill left behind
    node = None
    try:
        for rnd in range(1, ROUNDS + 1):
            node = _Node(model_path, store_dir)
            ids = [rnd * 1000 + i for i in range(WINDOWS_PER_ROUND)]
            for i, w in enumerate(ids):  # one at a time, as a segmenter sends them
                peer.label(node, window_to_msg(synthetic_window(KINDS[i % 3], rng), w, 'base'))
            # Only the killed process's: the new one may be saving the model its start-up
            # retraining made, through a temporary file of its own (another name).
            survived = left & set(store_dir.glob('*.tmp'))
            assert not survived, f'a temporary file survived the restart: {survived}'
            # The version never goes back: every label after the restart carries at least
            # the highest version announced before the kill.
            assert min(peer.labels[w].model_version for w in ids) >= highest_version

            how = ('receipts', 'retraining', 'saving')[rnd % 3]
            n_before = int(kill_rng.integers(2, 12))
            # Corrections of this round's windows and of the previous round's (labelled
            # before the restart).
            _stream_until_kill_point(peer, node, how, n_before, ids + previous, rnd, rng)
            peer.spin(float(kill_rng.uniform(0, delays[how])))  # a random moment
            node.kill()
            kills[how] += 1
            peer.spin(0.2)  # receipts still in flight
            highest_version = max([highest_version, *node.versions])
            left = set(store_dir.glob('*.tmp'))

            # Back: every receipted correction is in the store, which opens cleanly; the
            # saved model loads.
            store = CorrectionStore(store_dir / 'corrections.sqlite')
            try:
                assert not store.warning, store.warning
                stamps = {c.stamp_ns for c in store.corrections(with_windows=False)}
            finally:
                store.close()
            lost = set(peer.receipts) - stamps
            assert not lost, f'round {rnd} ({how}): receipted but lost {sorted(lost)}'
            if (store_dir / 'model.npz').exists():
                assert SkillModel.load(store_dir / 'model.npz').model_version >= 2
            previous = ids

        # One more start: up on everything, no temporary file, the version kept.
        node = _Node(model_path, store_dir)
        label = peer.label(node, window_to_msg(synthetic_window('press', rng), 99_000, 'base'))
        assert label.model_version >= highest_version
        assert not left & set(store_dir.glob('*.tmp'))
        node.proc.send_signal(signal.SIGINT)
        node.proc.wait(60)
        assert node.proc.returncode == 0, ''.join(node.lines[-20:])
        # A clean stop lets a running retraining finish its save: nothing temporary is left.
        assert not list(store_dir.glob('*.tmp'))
    finally:
        if node is not None and node.proc.poll() is None:
            node.proc.kill()
            node.proc.wait()
        peer.close()
    assert len(peer.receipts) >= 2 * ROUNDS and all(kills.values()), (len(peer.receipts), kills)
    if peer.renewals:  # said, so that a CI log shows how often Fast DDS needed it
        warnings.warn(
            f'the peer asked through {peer.renewals} new participant(s) for a label a '
            'restarted classifier did not send to the old one (see _Peer)',
            stacklevel=1,
        )
