"""`kroco launch` keeps the graph up: restarts with back-off and a limit, hang detection,
Ctrl-C at any moment; a full disk under the recorder (issue 10, item 4)."""

from __future__ import annotations

import io
import os
import random
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil
import pytest

from kroco_ros.launch import Launcher, NodeSpec, RestartPolicy
from support.processes import KROCO


def _script(tmp_path: Path, name: str, body: str) -> str:
    path = tmp_path / name
    path.write_text(f'#!{sys.executable}\n{body}\n')
    path.chmod(0o755)
    return str(path)


def _supervise(specs, policy, timeout_s=30.0):
    out = io.StringIO()
    launcher = Launcher(specs, out=out, env=dict(os.environ), policy=policy)
    stop = threading.Event()
    timer = threading.Timer(timeout_s, stop.set)
    timer.start()
    try:
        launcher.start(stop)
        done = launcher.supervise(stop)
    finally:
        timer.cancel()
        launcher.stop()
    return done, launcher, out.getvalue()


def test_failing_node_is_restarted_with_back_off_up_to_the_limit(tmp_path):
    runs = tmp_path / 'runs'
    crash = _script(tmp_path, 'crash', f'open({str(runs)!r}, "a").write("x"); raise SystemExit(3)')
    t0 = time.monotonic()
    done, launcher, out = _supervise(
        [NodeSpec('crash', crash)], RestartPolicy(max_restarts=3, backoff_s=0.2)
    )
    assert done == {'crash': 3}
    assert runs.read_text() == 'xxxx'  # the first run and three restarts
    assert launcher.restarts == {'crash': 3}
    assert 'restarting it in 0.2 s (restart 1 of at most 3' in out
    assert 'restarting it in 0.8 s (restart 3 of at most 3' in out
    assert 'giving up' in out
    assert time.monotonic() - t0 >= 0.2 + 0.4 + 0.8


@pytest.mark.parametrize('code', [0, 2])
def test_node_that_ends_normally_or_refuses_its_setting_is_not_restarted(tmp_path, code):
    node = _script(tmp_path, 'node', f'raise SystemExit({code})')
    done, launcher, out = _supervise([NodeSpec('node', node)], RestartPolicy(max_restarts=5))
    assert done == {'node': code} and not launcher.restarts and 'restarting' not in out


def test_node_killed_by_a_signal_is_restarted_and_the_graph_stays_up(tmp_path):
    runs = tmp_path / 'runs'
    body = (
        f'import os, signal, time\nopen({str(runs)!r}, "a").write("x")\n'
        f'if len(open({str(runs)!r}).read()) == 1: os.kill(os.getpid(), signal.SIGKILL)\n'
        'time.sleep(60)'
    )
    node = _script(tmp_path, 'node', body)
    stay = _script(tmp_path, 'stay', 'import time; time.sleep(60)')
    specs = [NodeSpec('node', node), NodeSpec('stay', stay)]
    done, launcher, out = _supervise(specs, RestartPolicy(max_restarts=2, backoff_s=0.1), 4.0)
    assert done == {} and launcher.restarts == {'node': 1}
    assert 'node exited with -9; restarting it' in out
    assert runs.read_text() == 'xx'


def test_a_heartbeat_tick_that_raises_does_not_end_the_watch():
    # An exception out of a timer callback ends the executor's spin (the heartbeat's spin
    # thread ends quietly on it): every later hang would go unnoticed. The heartbeat says
    # the first bad tick and keeps asking.
    from kroco_ros.launch import Heartbeat

    class FlakyLauncher:
        def __init__(self):
            self.procs: dict = {}
            self.asked = 0
            self.said: list[str] = []

        @property
        def specs(self):
            self.asked += 1
            if self.asked <= 2:
                raise RuntimeError('one bad tick')
            return []

        def say(self, line):
            self.said.append(line)

    launcher = FlakyLauncher()
    heartbeat = Heartbeat(launcher, timeout_s=5.0, period_s=0.05)
    try:
        assert _wait_for(lambda: launcher.asked >= 5, 20), launcher.asked
    finally:
        heartbeat.close()
    assert heartbeat.errors == 2
    assert launcher.said == ['[kroco] heartbeat: RuntimeError: one bad tick; carrying on']


def test_a_node_that_never_answers_is_killed_once_its_start_up_allowance_is_over():
    # A node restarted after a SIGKILL can stay deaf to the participants that outlived the
    # killed one (Fast DDS 2.14, see Heartbeat): its service is discovered, but no question
    # reaches it. It has never answered, so the old rule (watch a node once it has
    # answered) never watched it. Here a real node whose executor never runs stands for
    # it, beside one that answers at once and one that answers each question late (its
    # executor busy for longer than the heartbeat waits before it asks again): a late
    # answer still counts.
    import rclpy
    from rclpy.context import Context

    from kroco_ros.launch import Heartbeat
    from kroco_ros.nodes.runner import SpinThread

    class Running:
        def poll(self):
            return None

    class ThreeNodes:
        def __init__(self):
            self.specs = [
                NodeSpec(n, 'unused', [], f'kroco_test_{n}') for n in ('deaf', 'live', 'slow')
            ]
            self.procs = {'deaf': Running(), 'live': Running(), 'slow': Running()}
            self.killed: list[tuple[str, float]] = []
            self.said: list[str] = []

        def kill_hung(self, name, silent_s):
            self.killed.append((name, silent_s))
            self.procs[name] = None  # gone, as after the launcher's kill

        def say(self, line):
            self.said.append(line)

    ctx = Context()
    rclpy.init(context=ctx)
    deaf = rclpy.create_node('kroco_test_deaf', context=ctx)  # never spun: never answers
    live = SpinThread()
    live.start(rclpy.create_node('kroco_test_live', context=live.context))
    slow = SpinThread()
    busy = rclpy.create_node('kroco_test_slow', context=slow.context)
    busy.create_timer(0.01, lambda: time.sleep(1.5))  # each question waits up to 1.5 s
    slow.start(busy)
    launcher = ThreeNodes()
    # Asked again well before the busy node answers.
    heartbeat = Heartbeat(launcher, timeout_s=5.0, period_s=0.1, startup_s=5.0, ask_again_s=0.5)
    try:
        assert _wait_for(lambda: launcher.killed, 60), 'the deaf node was never killed'
        time.sleep(2.0)  # the others keep answering meanwhile
        answered = {n: heartbeat.last_answer(n) for n in ('live', 'slow')}
    finally:
        heartbeat.close()
        live.close()
        slow.close()
        deaf.destroy_node()
        rclpy.shutdown(context=ctx)
    assert [n for n, _ in launcher.killed] == ['deaf'], launcher.killed
    # Killed for its silence since the first question, once the allowance was over.
    assert 5.0 < launcher.killed[0][1] < 5.0 + 1.0, launcher.killed
    assert all(answered.values()), answered
    assert heartbeat.errors == 0 and launcher.said == []


# -- the real graph ------------------------------------------------------------------------


def _launch(tmp_path, *extra):
    from conftest import ros_env

    proc = subprocess.Popen(
        [KROCO, 'launch', '--rate', '100', *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=ros_env(XDG_DATA_HOME=str(tmp_path / 'xdg')),
        start_new_session=True,  # its own process group, as in a terminal
    )
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    return proc, lines, reader


def _wait_for(pred, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.2)
    return False


def _child(proc, exe):
    for p in psutil.Process(proc.pid).children(recursive=True):
        try:
            if any(exe in a for a in p.cmdline()):
                return p
        except psutil.NoSuchProcess:
            pass
    return None


@pytest.mark.slow
def test_crashed_classifier_and_hung_segmenter_are_restarted(tmp_path):
    proc, lines, _ = _launch(tmp_path, '--hang-timeout', '6')

    def out() -> str:
        return ''.join(lines)

    try:
        # A first label: the graph is up and talking (the classifier's start line says
        # "windows" too, so the label's own form is waited for).
        assert _wait_for(lambda: '[classifier] [INFO] window ' in out(), 120), out()
        first = _child(proc, 'kroco-classifier')
        first.kill()
        assert _wait_for(lambda: 'classifier exited with -9; restarting it' in out(), 30), out()
        assert _wait_for(
            lambda: (c := _child(proc, 'kroco-classifier')) is not None and c.pid != first.pid, 30
        )
        seg = _child(proc, 'kroco-segmenter')
        seg.suspend()  # a hang: its DDS participant stays, its executor answers nothing
        assert _wait_for(lambda: 'segmenter has not answered its heartbeat' in out(), 60), out()
        assert _wait_for(lambda: 'segmenter exited with -9; restarting it' in out(), 30), out()
        n = out().count('[classifier]')
        # The graph still labels: a window after both restarts.
        assert _wait_for(lambda: out().count(': ') and out().count('[classifier]') > n, 120)
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=60) == 0, out()[-2000:]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert 'Traceback' not in out(), out()


@pytest.mark.slow
def test_ctrl_c_at_random_moments_exits_0_without_tracebacks(tmp_path):
    rng = random.Random(int(os.environ.get('KROCO_CTRL_C_SEED', '10')))
    for delay in [rng.uniform(lo, hi) for lo, hi in ((0, 1), (1, 3), (3, 6), (6, 10))]:
        proc, lines, reader = _launch(tmp_path)
        try:
            time.sleep(delay)
            kids = psutil.Process(proc.pid).children(recursive=True)
            os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
            rc = proc.wait(timeout=60)
            reader.join(timeout=10)  # every line read: its output ends with the last node's
            out = ''.join(lines)
            assert rc == 0, f'{delay:.2f} s: rc {rc}\n{out[-2000:]}'
            assert 'Traceback' not in out, f'{delay:.2f} s:\n{out}'
            _, alive = psutil.wait_procs(kids, timeout=10)
            assert not alive, f'{delay:.2f} s: nodes left behind'
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)


# -- a full disk under the recorder --------------------------------------------------------

_WRITE_UNDER_LIMIT = r"""
import os, resource, sys
from kroco_ros.bags.writer import BagWriter
limit = int(sys.argv[2])
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))  # EFBIG past it, like a full disk
w = BagWriter(sys.argv[1], chunk_bytes=4096, flush_interval_s=0.0, compress=False)
cid = w.add_topic('/wrench', 'geometry_msgs/msg/WrenchStamped')
for n in range(2000):
    w.write(cid, 10**18 + n * 10**6, os.urandom(100))
w.close()
print(w.flushed_messages, w.lost_messages)
print(w.write_error)
"""


def test_full_disk_under_the_recorder_keeps_what_was_written(tmp_path):
    """RLIMIT_FSIZE (Python ignores SIGXFSZ, so writes fail with EFBIG) stands in for a
    full disk: the same OSError path as ENOSPC, and needs no root or loop device."""
    from kroco_ros.bags.reader import BagReader

    r = subprocess.run(
        [sys.executable, '-c', _WRITE_UNDER_LIMIT, str(tmp_path / 'b'), '60000'],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    counts, why = r.stdout.strip().splitlines()
    flushed, lost = map(int, counts.split())
    assert flushed > 0 and lost > 0
    assert 'takes no more messages' in why and 'File too large' in why
    assert (tmp_path / 'b' / 'b.mcap').stat().st_size <= 60000
    reader = BagReader(tmp_path / 'b')  # readable: up to the last complete chunk
    assert reader.info.unfinished and reader.info.message_count >= flushed * 0.5
    assert resource.getrlimit(resource.RLIMIT_FSIZE)[0] == resource.RLIM_INFINITY


# -- a parameter a node refuses (issue 20 item 3) -------------------------------------------


def _launch_with_params(tmp_path, text: str, *args: str) -> subprocess.CompletedProcess:
    from conftest import ros_env

    path = tmp_path / 'params.yaml'
    path.write_text(text)
    return subprocess.run(
        [KROCO, 'launch', '--no-driver', '--params-file', str(path), *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=ros_env(),
    )


@pytest.mark.parametrize(
    ('text', 'says'),
    [
        (
            'kroco_classifier:\n  ros__parameters:\n    window_cache_size: -5\n',
            'kroco_classifier: parameter window_cache_size = -5: must be an integer from 1 '
            'to 100000 (in ',
        ),
        (
            'kroco_segmenter:\n  ros__parameters:\n    force_threshold: "two"\n',
            "kroco_segmenter: parameter force_threshold = 'two': must be a number with a decimal",
        ),
        ('kroco_segmenter:\n  ros__parameters:\n    force_threshold: [1, 2\n', 'is not YAML'),
    ],
)
def test_a_bad_params_file_is_refused_before_any_node_starts(tmp_path, text, says):
    r = _launch_with_params(tmp_path, text)
    assert r.returncode == 2 and r.stdout == '', r.stdout  # nothing started
    (line,) = r.stderr.splitlines()
    assert line.startswith('kroco launch: error: ') and says in line, line


def test_a_node_that_refuses_its_parameter_ends_in_one_line_and_is_not_restarted(tmp_path):
    """`nan` is a string to PyYAML, so `kroco launch` leaves it to the node, which ROS
    gives a double NaN: the segmenter ends with its line and exit 2, and the launcher stops
    the graph without restarting it."""
    r = _launch_with_params(
        tmp_path,
        'kroco_segmenter:\n  ros__parameters:\n    force_threshold: nan\n',
        '--max-restarts',
        '3',
        '--hang-timeout',
        '0',
    )
    out = r.stdout.splitlines()
    refusals = [line for line in out if 'error:' in line]
    assert refusals == [
        '[segmenter]  kroco-segmenter: error: parameter force_threshold = nan: must be a number '
        'above 0 and at most 10000'
    ], r.stdout
    assert '[kroco] segmenter exited with 2; stopping the rest' in out, r.stdout
    assert 'restarting' not in r.stdout and 'Traceback' not in r.stdout + r.stderr
    assert r.returncode == 1
