"""kroco-executor (nodes/executor.py) against the simulated driver with no scripted teacher,
in one process: a press program (from the KROCO dataset entry 25, placed at the scene's
work point, its approach shortened) runs to success and holds its force within 10 %; an
abort mid-press makes the next command a hold with no wrench, and nothing more follows;
with a sensor stream of the test's own, a NaN wrench and a stream that stops make it hold
with no wrench, and it carries on when they are good again. A program that does not load
is one line."""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import String

from kroco_ros.core.execution import Move, read_program, write_program
from kroco_ros.messages.convert import decode_pose, decode_wrench
from support.rosutil import spin_until, wait_for_subscribers

DATASET = 'src/kroco_ros/data/kroco_sim.h5'
pytestmark = pytest.mark.xdist_group('executor_node')  # one driver, one program


@pytest.fixture(scope='module')
def press_program(tmp_path_factory):
    """Entry 25's press (22.97 N) at the table's work point, the approach from 1.5 cm."""
    from pathlib import Path

    from kroco_ros.cli import main
    from kroco_ros.cli.scene_change import placed

    tmp = tmp_path_factory.mktemp('executor')
    made = tmp / 'made.yaml'
    root = Path(__file__).resolve().parents[2]
    assert (
        main(['instances', str(root / DATASET), '--entry', '25', '--program', '-o', str(made)]) == 0
    )
    program = placed(read_program(made), 'table', 'cylinder', seed=0)
    (press,) = program.skills
    n = np.asarray(press.contact_normal)
    start = Move(press.task_position + 0.015 * n, program.steps[0].orientation)
    program = replace(program, steps=[start, replace(press, hold_s=1.0)])
    path = tmp / 'press.yaml'
    write_program(path, program)
    return path, press.force


class Peer:
    """The test's node: keeps the executor's commands and status (raw: the test's process
    also runs the driver and the executor, and must keep up), sends aborts."""

    def __init__(self, context, measured: bool = False, namespace: str = ''):
        import rclpy

        self.node = n = rclpy.create_node('peer', context=context, namespace=namespace)
        self.frames: list[bytes] = []
        self.wrenches: list[bytes] = []
        self.status: list[dict] = []
        self.measured: list[bytes] = []
        n.create_subscription(PoseStamped, 'target_frame', self.frames.append, 1000, raw=True)
        n.create_subscription(WrenchStamped, 'target_wrench', self.wrenches.append, 1000, raw=True)
        n.create_subscription(
            String, 'execution_status', lambda m: self.status.append(json.loads(m.data)), 100
        )
        if measured:
            n.create_subscription(WrenchStamped, 'wrench', self.measured.append, 1000, raw=True)
        self.pub_abort = n.create_publisher(String, 'abort', 10)

    def commanded_force(self, k: int) -> np.ndarray:
        return np.array(decode_wrench(self.wrenches[k])[1])

    def target(self, k: int) -> np.ndarray:
        return np.array(decode_pose(self.frames[k])[1])

    def measured_force(self, k: int) -> np.ndarray:
        return np.array(decode_wrench(self.measured[k])[1])


def _executor(context, path, namespace: str = '', **params):
    from kroco_ros.nodes.executor import ExecutorNode

    values = {'program_path': str(path), **params}
    return ExecutorNode(
        context=context,
        namespace=namespace,
        parameter_overrides=[Parameter(k, value=v) for k, v in values.items()],
    )


@pytest.fixture(scope='module')
def graph():
    """The commanded driver (the table, the cylinder) and the peer, one context for the
    module: the scene is built once, the two executor tests run on it in turn."""
    import rclpy
    from rclpy.context import Context

    from kroco_ros.nodes.driver import Driver

    ctx = Context()
    rclpy.init(context=ctx)
    over = dict(teacher='none', environment='table', tool='cylinder', start_delay_s=0.2)
    driver = Driver(
        context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in over.items()]
    )
    peer = Peer(ctx, measured=True)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(driver)
    ex.add_node(peer.node)
    assert spin_until(ex, lambda: len(peer.measured) > 5, 20)
    try:
        yield ctx, ex, driver, peer
    finally:
        driver.close()
        ex.shutdown()
        driver.destroy_node()
        peer.node.destroy_node()
        rclpy.shutdown(context=ctx)


def _run(ex, node, until, timeout_s: float) -> bool:
    ex.add_node(node)
    try:
        return spin_until(ex, until, timeout_s)
    finally:
        ex.remove_node(node)


def test_a_press_program_succeeds_and_holds_its_force_within_10_percent(graph, press_program):
    ctx, ex, _, peer = graph
    path, force = press_program
    node = _executor(ctx, path)
    try:
        assert _run(ex, node, node.done.is_set, 40), node.live.status()
        assert node.live.outcome == 'done', node.live.reason
        assert node.exit_code == 0
        spin_until(ex, lambda: peer.status and peer.status[-1]['state'] == 'done', 2)
        (result,) = [r for r in node.live.runner.results if r.kind == 'press']
        ctl = result.controller
        held = ctl.phase_forces('skill', settle_s=0.2)
        times = [t for t, phase, _, _ in ctl.trace if phase == 'skill']
        assert times[-1] - times[0] > 0.95  # the hold, 1 s (a loaded process skips samples)
        assert len(held) > 50
        assert np.all(np.abs(held - force) <= 0.1 * force), (held.min(), held.max(), force)
    finally:
        node.close()
        node.destroy_node()
    final = peer.status[-1]
    assert [r['outcome'] for r in final['results']] == ['done', 'done']
    assert final['lag']['samples'] >= node.live.samples  # and the ones held for lateness
    states = [s['state'] for s in peer.status]
    assert states[0] == 'waiting' and 'running' in states
    assert any(s['kind'] == 'press' and s['phase'] == 'skill' for s in peer.status)


def test_an_abort_mid_press_holds_with_no_wrench_at_once_and_for_good(graph, press_program):
    ctx, ex, driver, peer = graph
    path, force = press_program
    base = len(peer.wrenches)  # the module's earlier tests' commands
    node = _executor(ctx, path)
    ex.add_node(node)
    try:
        assert spin_until(ex, lambda: node.live.runner.phase == 'skill', 30), node.live.status()
        spin_until(ex, lambda: False, 0.2)  # well into the press: the force commanded
        assert np.linalg.norm(peer.commanded_force(-1)) > 0.5 * force
        at_abort = []  # the executor's count of commands and its latest pose then
        abort = node.live.abort

        def spied(reason):
            at_abort.append((node.published, node.live.pose[0].copy()))
            return abort(reason)

        node.live.abort = spied
        peer.pub_abort.publish(String(data='test: stop'))
        assert spin_until(ex, node.done.is_set, 2)
        ((published, where),) = at_abort
        assert node.live.outcome == 'aborted' and 'test: stop' in node.live.reason
        assert node.exit_code == 1
        spin_until(ex, lambda: False, 0.6)  # past the driver's abort hold
        # One command in the abort's callback, none after it: it stays stopped.
        assert node.published == published + 1
        assert len(peer.wrenches) - base == node.published  # all of them came
        assert not peer.commanded_force(-1).any()  # a hold: no wrench ...
        assert np.linalg.norm(peer.target(-1) - where) < 1e-9  # ... where the tool is
        assert driver.commands.mailbox.aborts == 1
        measured = np.mean([peer.measured_force(k)[2] for k in range(-25, 0)])
        assert abs(measured) < 0.25 * force  # the force it pressed with is gone
        assert peer.status[-1]['state'] == 'aborted'
    finally:
        ex.remove_node(node)
        node.close()
        node.destroy_node()


def test_bad_or_missing_input_holds_with_no_wrench_and_it_carries_on(ros_context, tmp_path):
    """A stream of the test's own (no driver): a NaN wrench holds, a stream that stops
    for 0.3 s holds once after input_timeout_s, and it carries on when it is good."""
    import rclpy

    from kroco_ros.core.execution import Program

    q = np.array([1.0, 0.0, 0.0, 0.0])
    path = tmp_path / 'move.yaml'
    write_program(path, Program([Move(np.array([0.5, 0.0, 0.05]), q, 0.001)]))  # 50 s
    # A namespace of its own: the module's driver may still publish on the domain.
    node = _executor(ros_context, path, namespace='fake', input_timeout_s=0.1)
    peer = Peer(ros_context, namespace='fake')
    sensor = rclpy.create_node('sensor', context=ros_context, namespace='fake')
    pub_w = sensor.create_publisher(WrenchStamped, 'wrench', 100)
    pub_p = sensor.create_publisher(PoseStamped, 'pose', 100)
    ex = SingleThreadedExecutor(context=ros_context)
    for n in (node, peer.node, sensor):
        ex.add_node(n)
    pose = np.array([0.5, 0.0, 0.10])

    def publish(seconds: float, force=(0.0, 0.0, 0.0), until=lambda: True) -> None:
        """The stream at about 250 Hz for `seconds`, then on until `until()` (the test,
        the executor and the peer share one process, on a loaded machine)."""
        start = time.monotonic()
        while time.monotonic() - start < seconds or not until():
            assert time.monotonic() - start < 10.0, node.live.status()
            stamp = sensor.get_clock().now().to_msg()
            p, w = PoseStamped(), WrenchStamped()
            p.header.stamp = w.header.stamp = stamp
            p.header.frame_id = w.header.frame_id = 'base'
            p.pose.position.x, p.pose.position.y, p.pose.position.z = (float(v) for v in pose)
            p.pose.orientation.x, p.pose.orientation.w = 1.0, 0.0
            w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = (float(v) for v in force)
            pub_p.publish(p)
            pub_w.publish(w)
            spin_until(ex, lambda: False, 0.004)

    def quiet() -> int:
        """Nothing published until the executor has sent nothing for 0.3 s and the peer
        has all it sent; how many it sent."""
        while True:
            n = node.published
            spin_until(ex, lambda: False, 0.3)
            if node.published == n and len(peer.wrenches) == n:
                return n

    def state() -> str:
        return node.live.status()['state']

    try:
        assert wait_for_subscribers(ex, [pub_w, pub_p])
        publish(0.5, until=lambda: state() == 'running' and len(peer.wrenches) > 5)
        assert peer.target(-1)[2] < pose[2]  # moving down
        publish(0.05, force=(math.nan, 0.0, 0.0), until=lambda: state() == 'holding')
        quiet()
        assert peer.target(-1)[2] == pytest.approx(pose[2])  # held where the tool is ...
        assert not peer.commanded_force(-1).any()  # ... with no wrench
        k = node.live.samples
        publish(0.2, until=lambda: state() == 'running' and node.live.samples > k)  # on
        # The stream stops: a hold after input_timeout_s, nothing after it.
        n = quiet()
        assert state() == 'holding' and node.live.status()['reason'] in (
            'no wrench for 0.1 s',
            'samples handled more than 0.1 s late',  # a starved process: held already
        )
        assert peer.target(-1)[2] == pytest.approx(pose[2])
        assert not peer.commanded_force(-1).any()
        spin_until(ex, lambda: False, 0.3)
        assert node.published == n, (
            node.live.status(),
            [(peer.target(k)[2], peer.commanded_force(k)) for k in range(n, len(peer.wrenches))],
            node.live.lag(),
        )
        publish(0.2, until=lambda: state() == 'running')
        assert not node.live.ended and node.limiter.total >= 2
    finally:
        for n in (node, peer.node, sensor):
            ex.remove_node(n)
        node.close()
        for n in (node, peer.node, sensor):
            n.destroy_node()
        ex.shutdown()


def test_a_program_that_does_not_load_is_one_line(ros_context, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(
        'program: 1\nsteps:\n- move: {position: [0.5, 0.0], orientation: [0, 0, 0, 1]}\n'
    )
    with pytest.raises(ValueError, match=r'move\.position') as e:
        _executor(ros_context, bad)
    assert str(e.value) == f'{bad}: line 3: step 1: move.position must be a list of 3 numbers'
    with pytest.raises(ValueError, match=r'^no program: set the parameter program_path'):
        _executor(ros_context, '')
