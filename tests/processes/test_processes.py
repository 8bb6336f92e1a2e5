"""The real executables as separate processes: labels arrive, and stopping leaves nothing behind."""

import signal
import subprocess
import sys
import threading
import time

import psutil
import pytest

pytest.importorskip('rclpy')

from conftest import ros_env
from support.processes import KROCO
from support.rosutil import Listener, spin_until

pytestmark = pytest.mark.slow


def _start(tmp_path, *extra):
    env = ros_env(XDG_DATA_HOME=str(tmp_path / 'xdg'))
    proc = subprocess.Popen(
        [KROCO, 'launch', '--rate', '100', *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    lines = []
    threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True).start()
    return proc, lines


def _children(proc, n=3, timeout=15.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        kids = psutil.Process(proc.pid).children(recursive=True)
        if len(kids) >= n:
            return kids
        time.sleep(0.1)
    raise AssertionError(f'expected {n} node processes')


def _all_logged(lines, names=('driver', 'segmenter', 'classifier'), timeout=60.0) -> bool:
    """Every node has printed a line: they are up, so a signal meets running nodes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(any(f'[{n}]' in line for line in list(lines)) for n in names):
            return True
        time.sleep(0.1)  # polling the condition, not waiting a fixed time
    return False


def _gone(procs, timeout=10.0):
    _, alive = psutil.wait_procs(procs, timeout=timeout)
    return not alive


def test_graph_labels_a_scripted_demonstration_and_stops_on_sigterm(ros_context, tmp_path):
    from kroco_msgs.msg import SkillAnnotation, SkillLabel

    listener = Listener(
        ros_context,
        'observer',
        {'skill_labels': SkillLabel, 'annotations': SkillAnnotation},
        final_only=True,
    )
    ex = listener.executor
    labels, annotations = listener.got['skill_labels'], listener.got['annotations']
    proc, lines = _start(tmp_path, '--skills', 'press', 'touch', '--seed', '3')
    try:
        kids = _children(proc)
        assert spin_until(ex, lambda: len(labels) >= 2 and len(annotations) >= 2, 120), ''.join(
            lines[-30:]
        )
        assert {a.skill for a in annotations[:2]} == {'press', 'touch'}
        for m in labels:
            assert m.skill in m.skills and 0 < m.confidence <= 1
            assert abs(sum(m.probabilities) - 1) < 1e-4
        # Each label's window lies within a demonstration (it is a contact, not free motion).
        spans = [
            (a.start.sec + a.start.nanosec * 1e-9, a.end.sec + a.end.nanosec * 1e-9)
            for a in annotations
        ]
        for m in labels[:2]:
            mid = (m.start.sec + m.start.nanosec * 1e-9 + m.end.sec + m.end.nanosec * 1e-9) / 2
            assert any(a - 0.5 <= mid <= b + 0.5 for a, b in spans)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 0
        assert _gone(kids), 'node processes left behind'
    finally:
        if proc.poll() is None:
            proc.kill()
        listener.close()
    out = ''.join(lines)
    for name in ('driver', 'segmenter', 'classifier'):
        assert f'[{name}]' in out, f'no log lines prefixed with {name}'
    assert 'Traceback' not in out, out


def test_demo_shows_warnings_and_each_nodes_final_report(tmp_path):
    """`kroco demo` runs the nodes at warn level: their informational lines stay out of
    the output, their final reports (logger <node>.report, nodes/runner.py) stay in."""
    import re

    r = subprocess.run(
        [KROCO, 'demo', '--skills', 'touch', '--rate', '100', '--seed', '3'],
        capture_output=True,
        text=True,
        env=ros_env(XDG_DATA_HOME=str(tmp_path / 'xdg')),
        timeout=300,
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    for node, report in (
        ('driver', 'published'),
        ('segmenter', 'received wrench='),
        ('classifier', 'labelled 1 windows'),
    ):
        assert re.search(rf'^\[{node}\]\s+\[INFO\] {report}', out, re.M), out
    assert not re.search(r'\[INFO\] (window \d+:|teaching finished|demonstrated )', out), out
    assert 'accuracy 100.0 %' in out and 'Traceback' not in out, out


# What rclpy's signal thread does on SIGTERM when the executor has taken its wake-up (the
# guard condition) first, as on a busy machine: it shuts the context (rcl_shutdown), and that
# wakes nothing. Here the executor is idle in its wait (a segmenter with no traffic, as at
# the end of `kroco demo`) when the context is shut under it.
_LOST_WAKE = """
import sys, threading, time
import rclpy
from kroco_ros.nodes.runner import run_node
from kroco_ros.nodes.segmenter import Segmenter

def shut_when_waiting(context):
    main = threading.main_thread().ident
    while sys._current_frames()[main].f_code.co_name != '_wait_for_ready_callbacks':
        time.sleep(0.01)
    time.sleep(0.2)
    context.handle.shutdown()

def spin(node):
    threading.Thread(target=shut_when_waiting, args=(node.context,), daemon=True).start()
    rclpy.spin(node)

run_node('kroco-segmenter', Segmenter, spin=spin)
"""


def test_a_node_ends_with_its_report_when_its_context_is_shut_with_no_wake_up():
    """The root cause of a segmenter that sometimes printed no report at the end of `kroco
    demo` and was SIGKILLed (exit 1): an idle node must notice a shut context by itself."""
    try:
        r = subprocess.run(
            [sys.executable, '-c', _LOST_WAKE],
            capture_output=True,
            text=True,
            env=ros_env(),
            timeout=60,
        )
    except subprocess.TimeoutExpired as e:
        raise AssertionError(f'the idle node never ended: {e.stdout!r} {e.stderr!r}') from None
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert 'received wrench=0' in out and 'Traceback' not in out, out


@pytest.mark.parametrize('how', ['sigint', 'sigkill'])
def test_no_orphans_when_the_launcher_is_interrupted_or_killed(tmp_path, how):
    proc, lines = _start(tmp_path, '--skills', 'touch')
    try:
        kids = _children(proc)
        assert _all_logged(lines), ''.join(lines[-20:])
        proc.send_signal(signal.SIGINT if how == 'sigint' else signal.SIGKILL)
        rc = proc.wait(timeout=30)
        if how == 'sigint':
            assert rc == 0, ''.join(lines[-20:])
        assert _gone(kids), 'node processes outlived the launcher'
    finally:
        if proc.poll() is None:
            proc.kill()


def test_bad_arguments_give_one_readable_line():
    for args, expected in (
        (['launch', '--skills', 'juggle'], "unknown skill 'juggle'"),
        (['launch', '--params-file', '/nonexistent.yaml'], 'no such file'),
        (['launch', '--rate', '5000'], 'must be a number from 50 to 1000 [Hz]'),
    ):
        r = subprocess.run(
            [KROCO, *args], capture_output=True, text=True, env=ros_env(), timeout=60
        )
        assert r.returncode == 2
        err = r.stderr.strip().splitlines()
        assert len(err) == 1 and expected in err[0], r.stderr


def test_help_describes_every_subcommand():
    from kroco_ros.cli import SUBCOMMANDS

    r = subprocess.run([KROCO, '--help'], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    for name in SUBCOMMANDS:
        assert name in r.stdout
        sub = subprocess.run([KROCO, name, '--help'], capture_output=True, text=True, timeout=60)
        assert sub.returncode == 0 and 'usage: kroco ' + name in sub.stdout, name
