"""The force-policy graph as separate processes (`kroco launch --policy`), and a live
teaching session recorded by `kroco bag record` that `kroco policy from-bag` learns from.
Nothing timed: the assertions are on what arrives and what the recording holds."""

import signal

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')

from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from kroco_ros.bags.reader import BagReader
from kroco_ros.bags.typestore import kroco_typestore
from kroco_ros.cli import main
from kroco_ros.core.policy.force_policy import ForcePolicy, read_demonstrations
from kroco_ros.nodes.driver import Driver
from kroco_ros.sim.ballbox import evaluation as pe
from kroco_ros.sim.ballbox.spec import load_spec
from support.processes import KROCO, Proc, with_node_executables
from support.rosutil import spin_until

pytestmark = pytest.mark.slow


@pytest.fixture
def procs():
    started = []

    def start(args, env=None):
        started.append(Proc(args, env=env))
        return started[-1]

    yield start
    for p in started:
        p.kill()


@pytest.fixture(scope='module')
def policy_path(tmp_path_factory):
    spec = load_spec()
    path = tmp_path_factory.mktemp('policy') / 'ballbox_policy.npz'
    pe.train_policy(spec, pe.teach(spec, per_start=1)).save(path)
    return path


def _messages(bag, topic):
    store = kroco_typestore()
    reader = BagReader(bag)
    t = reader.info.topic(topic)
    assert t is not None, f'{bag} has no {topic}'
    return [store.deserialize_cdr(d, t.msgtype) for _, _, d in reader.messages([topic])]


def test_kroco_launch_policy_gets_the_ball_out_and_the_recorder_keeps_its_topics(
    procs, tmp_path, policy_path
):
    bag = tmp_path / 'policy_run'
    rec = procs(
        [KROCO, 'bag', 'record', str(bag), '--topics', 'wrench', 'joint_velocity_commands']
        + ['conditioned_wrench']
    )
    rec.wait_line('recording')
    shims = tmp_path / 'bin'
    shims.mkdir()
    graph = procs(
        [KROCO, 'launch', '--policy', str(policy_path), '--ball-start', '-0.8', '-0.8']
        + ['--max-restarts', '0'],
        env=with_node_executables(shims),
    )
    assert graph.finish(timeout=180) == 0, ''.join(graph.lines)
    out = ''.join(graph.lines)
    assert '[driver]' in out and '[policy]' in out and '[conditioner]' in out, out
    assert 'the ball is out of the box after' in out, out
    rec.p.send_signal(signal.SIGINT)
    assert rec.finish() == 0, ''.join(rec.lines)
    # What the policy process told the driver process, as the recorder heard it.
    commands = np.array([m.data for m in _messages(bag, 'joint_velocity_commands')])
    assert commands.shape[1] == 7 and len(commands) > 50
    moving = np.any(commands != 0, axis=0)
    assert moving[5] and moving[6] and not moving[:5].any(), 'only joints 6 and 7 carry it'
    # The haptic channel, kroco-conditioner's: one conditioned wrench per wrench, its stamp.
    haptic = _messages(bag, 'conditioned_wrench')
    assert len(haptic) > 50 and all(m.header.frame_id == 'base' for m in haptic)
    stamps = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in haptic]
    wrenches = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in _messages(bag, 'wrench')]
    # (from the first stamp the recorder holds of both: it may have heard either one later)
    first = max(stamps[0], wrenches[0])
    stamps, wrenches = [s for s in stamps if s >= first], [s for s in wrenches if s >= first]
    assert stamps == wrenches[: len(stamps)] and len(stamps) >= len(wrenches) - 1, (
        len(stamps),
        len(wrenches),
    )


def _in_order(held: list, sent: list) -> bool:
    """Whether `held` (each command repeated while it is held) is a subsequence of `sent`."""
    i = 0
    for c in held:
        while i < len(sent) and sent[i] != c:
            i += 1
        if i == len(sent):
            return False
    return True


class ScriptedTeleoperator:
    """A person at the haptic device, scripted: tilt the box toward the wall next to the
    hole, then along it toward the hole (the paper's strategy), on the joint positions
    alone (no ball position), by elapsed time. Starts once the driver and the recorder
    listen, so the recording holds the whole demonstration."""

    def __init__(self, node, home, wrench_pub, switch_s=1.5):
        self.node, self.home, self.wrench_pub, self.switch_s = (
            node,
            np.asarray(home),
            wrench_pub,
            switch_s,
        )
        self.pub = node.create_publisher(Float64MultiArray, 'joint_velocity_commands', 10)
        node.create_subscription(JointState, 'joint_states', self._on_joints, 100)
        self.sent: list[tuple[float, ...]] = []
        self.t0 = None

    def _on_joints(self, msg: JointState) -> None:
        if self.pub.get_subscription_count() < 2 or self.wrench_pub.get_subscription_count() < 1:
            return  # the driver and the recorder are not both listening yet
        now = self.node.get_clock().now().nanoseconds * 1e-9
        self.t0 = now if self.t0 is None else self.t0
        target = (0.2, 0.0) if now - self.t0 < self.switch_s else (0.1, 0.2)
        tilt = np.asarray(msg.position)[5:7] - self.home[5:7]
        v = [0.0] * 7
        v[5], v[6] = (float(np.clip(3.0 * (g - x), -0.4, 0.4)) for g, x in zip(target, tilt))
        out = Float64MultiArray()
        out.data = v
        self.pub.publish(out)
        self.sent.append(tuple(v))


def test_a_teleoperated_session_recorded_by_kroco_bag_record_trains_a_policy(
    procs, tmp_path, ros_context
):
    import rclpy

    bag = tmp_path / 'teaching'
    rec = procs([KROCO, 'bag', 'record', str(bag)])  # the default topics hold the policy's
    rec.wait_line('recording')
    spec = load_spec()
    driver = Driver(
        context=ros_context,
        parameter_overrides=[
            Parameter('scene', value='ballbox'),
            Parameter('ball_start', value=[-0.8, -0.8]),
            Parameter('max_duration_s', value=30.0),
        ],
    )
    node = rclpy.create_node('teleoperator', context=ros_context)
    teacher = ScriptedTeleoperator(node, spec.home, driver.ballbox.pub_wrench)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(driver)
    ex.add_node(node)
    try:
        assert spin_until(ex, driver.done.is_set, 120)
    finally:
        driver.close()
        ex.shutdown()
        driver.destroy_node()
        node.destroy_node()
    assert teacher.sent and driver.ballbox.ball_out_s is not None, 'the teacher failed'
    rec.p.send_signal(signal.SIGINT)
    assert rec.finish() == 0, ''.join(rec.lines)

    demos = tmp_path / 'demos.h5'
    assert main(['policy', 'from-bag', str(bag), '-o', str(demos)]) == 0
    (d,), _, meta = read_demonstrations(demos)  # one unbroken stream: one demonstration
    assert abs(meta['rate_hz'] - spec.sample_hz) < 2
    sent = set(teacher.sent)
    held = [tuple(c) for c in d.command if np.any(c != 0)]
    # Every command of the demonstration is one the teacher sent (bytes unchanged), held in
    # the order it was sent, and many of them are in it. How many of the sent ones a sample
    # catches depends on the load (two sent between two samples: the later one is held), so
    # the count asked for is the other test's, not a share of what was sent.
    assert held and set(held) <= sent
    assert _in_order(held, teacher.sent), 'commands held out of the order they were sent'
    assert len(set(held)) > 50
    moved = np.ptp(d.joint_position, axis=0)
    assert moved[5] > 0.1 and moved[6] > 0.1 and moved[:5].max() < 1e-3
    model = tmp_path / 'policy.npz'
    assert main(['policy', 'train', str(demos), '-o', str(model), '--states', '3']) == 0
    assert ForcePolicy.load(model).joints == (5, 6)
