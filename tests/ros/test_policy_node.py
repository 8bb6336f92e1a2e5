"""kroco-policy drives the simulated arm in the ball-in-box scene (driver scene:=ballbox),
stops commanding motion on bad input and for good on an abort; kroco-conditioner with the
policy's model renders what the policy conditions on."""

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray, String

from kroco_ros.messages.convert import decode_stamp, time_to_ns
from kroco_ros.nodes.conditioner import ConditionerNode
from kroco_ros.nodes.driver import Driver
from kroco_ros.nodes.policy import PolicyNode
from kroco_ros.sim.ballbox import evaluation as pe
from kroco_ros.sim.ballbox.spec import load_spec
from support.rosutil import spin_until, wait_for_subscribers


@pytest.fixture(scope='module')
def policy_path(tmp_path_factory):
    spec = load_spec()
    policy = pe.train_policy(spec, pe.teach(spec, per_start=1))
    path = tmp_path_factory.mktemp('policy') / 'ballbox_policy.npz'
    policy.save(path)
    return path


class RecordingPolicy(PolicyNode):
    """kroco-policy keeping what its PolicyRunner conditioned, by wrench stamp."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.conditioned: dict[int, np.ndarray] = {}

    def _on_wrench(self, buf: bytes) -> None:
        before = None if self.runner is None else self.runner.cond_last
        super()._on_wrench(buf)
        c = None if self.runner is None else self.runner.cond_last
        if c is not None and c is not before:
            self.conditioned[decode_stamp(buf)] = c.copy()


#: How close kroco-conditioner's conditioned wrench is to the policy's own, per component
#: [N, Nm]: the same code on the same doubles, so the same to rounding.
SAME_AS_POLICY = 1e-9


def test_the_policy_gets_the_ball_out_and_the_conditioner_renders_what_it_conditions_on(
    ros_context, policy_path
):
    import rclpy

    driver = Driver(
        context=ros_context,
        parameter_overrides=[
            Parameter('scene', value='ballbox'),
            Parameter('ball_start', value=[-0.8, -0.8]),
            Parameter('start_delay_s', value=1.0),
            Parameter('max_duration_s', value=30.0),
        ],
    )
    model = [Parameter('model_path', value=str(policy_path))]
    policy = RecordingPolicy(context=ros_context, parameter_overrides=model)
    conditioner = ConditionerNode(
        context=ros_context,
        parameter_overrides=[Parameter('policy_model_path', value=str(policy_path))],
    )
    peer = rclpy.create_node('haptic_device', context=ros_context)
    haptic: list[WrenchStamped] = []
    wrenches: list[int] = []
    peer.create_subscription(WrenchStamped, 'conditioned_wrench', haptic.append, 1000)
    peer.create_subscription(
        WrenchStamped, 'wrench', lambda m: wrenches.append(time_to_ns(m.header.stamp)), 1000
    )
    ex = SingleThreadedExecutor(context=ros_context)
    for n in (driver, policy, conditioner, peer):
        ex.add_node(n)
    try:
        assert spin_until(ex, driver.done.is_set, 90)
        spin_until(ex, lambda: False, 0.5)  # what is on its way arrives
        spin_until(ex, lambda: len(haptic) == conditioner.published, 3.0)
    finally:
        driver.close()
        policy.close()
        ex.shutdown()
        for n in (driver, policy, conditioner, peer):
            n.destroy_node()
    assert driver.ballbox.ball_out_s is not None, 'the ball stayed in the box'
    assert driver.ballbox.commanded_samples > 10
    assert policy.commands > 100
    # One conditioned wrench per wrench, with its stamp, in the base frame (the driver
    # publishes a sample's pose before its wrench, so none waits for a pose); the same
    # samples as the policy conditioned, and every wrench the device heard among them.
    stamps = [time_to_ns(m.header.stamp) for m in haptic]
    assert conditioner.skipped == 0 and conditioner.published == len(haptic) > 100
    assert stamps == sorted(policy.conditioned) and set(wrenches) <= set(stamps)
    assert all(m.header.frame_id == 'base' for m in haptic)
    # The same numbers as the policy's own conditioning, sample by sample.
    diff = max(np.max(np.abs(_wrench(m) - policy.conditioned[s])) for s, m in zip(stamps, haptic))
    assert diff < SAME_AS_POLICY, diff


def _wrench(m: WrenchStamped) -> np.ndarray:
    f, t = m.wrench.force, m.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def test_the_policy_stops_on_nan_and_other_frames_and_resumes(ros_context, policy_path):
    import rclpy

    node = PolicyNode(
        context=ros_context, parameter_overrides=[Parameter('model_path', value=str(policy_path))]
    )
    conditioner = ConditionerNode(
        context=ros_context,
        parameter_overrides=[Parameter('policy_model_path', value=str(policy_path))],
    )
    peer = rclpy.create_node('peer', context=ros_context)
    got, cond = [], []
    peer.create_subscription(Float64MultiArray, 'joint_velocity_commands', got.append, 1000)
    peer.create_subscription(WrenchStamped, 'conditioned_wrench', cond.append, 1000)
    pub_w = peer.create_publisher(WrenchStamped, 'wrench', 100)
    pub_p = peer.create_publisher(PoseStamped, 'pose', 100)
    pub_abort = peer.create_publisher(String, 'abort', 10)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(conditioner)
    ex.add_node(peer)
    spec = load_spec()
    from kroco_ros.sim.ballbox.scene import BallBox

    sim = BallBox(spec, spec.start_xy([-0.8, -0.8]), noise=False)
    sample = sim.read()
    sim.close()
    pose = PoseStamped()
    pose.header.frame_id = 'base'
    pp, po = pose.pose.position, pose.pose.orientation
    pp.x, pp.y, pp.z = (float(v) for v in sample.position)
    po.x, po.y, po.z, po.w = (float(v) for v in sample.orientation)

    def send(n, torque_scale=1.0, frame='base', nan=False):
        for _ in range(n):
            m = WrenchStamped()
            m.header.frame_id = frame
            m.header.stamp = node.get_clock().now().to_msg()
            w = m.wrench
            f, t = sample.force, sample.torque
            w.force.x, w.force.y, w.force.z = (float(v) for v in f)
            w.torque.x, w.torque.y, w.torque.z = (float(v) * torque_scale for v in t)
            if nan:
                w.torque.x = float('nan')
            pub_p.publish(pose)
            pub_w.publish(m)
            spin_until(ex, lambda: False, 0.008)

    try:
        assert wait_for_subscribers(ex, [pub_w, pub_p, pub_abort])
        assert spin_until(ex, lambda: min(p.get_subscription_count() for p in (pub_w, pub_p)) == 2)
        send(60)
        moving = [np.asarray(m.data) for m in got[-10:]]
        assert any(np.any(v != 0) for v in moving), 'valid input: the policy moves'
        # The haptic channel (kroco-conditioner with the policy's model): the box's weight
        # compensated, the ball's remains; the policy itself publishes none.
        assert node.count_publishers('conditioned_wrench') == 1
        c = cond[-1].wrench
        ball = spec.ball_mass * 9.81
        assert abs(sample.torque[1]) > 1.0, 'the raw wrench holds the box (0.4 kg at 0.22 m)'
        assert abs(c.force.z + ball) < 0.3 and abs(c.torque.y) < 0.5
        for kind in ({'nan': True}, {'frame': 'tool0'}, {'torque_scale': 30.0}):
            send(60, **kind)
            assert np.all(np.asarray(got[-1].data) == 0), kind
            send(60)
            assert np.any(np.asarray(got[-1].data) != 0), f'resumes after {kind}'
        # The stream stops: the watchdog commands zero.
        n = len(got)
        spin_until(ex, lambda: len(got) > n + 3, 2.0)
        assert np.all(np.asarray(got[-1].data) == 0)
        # An abort while it moves: zero at once, and zero from then on on valid input.
        send(60)
        assert np.any(np.asarray(got[-1].data) != 0)
        n = len(got)
        pub_abort.publish(String(data='the teacher pressed stop'))
        assert spin_until(ex, lambda: node.aborted is not None and len(got) > n, 2.0)
        assert np.all(np.asarray(got[n].data) == 0), 'the first command after it is zero'
        send(120)
        assert len(got) > n + 100 and all(np.all(np.asarray(m.data) == 0) for m in got[n:])
        assert node.aborted == 'the teacher pressed stop'
    finally:
        ex.shutdown()
        node.destroy_node()
        conditioner.destroy_node()
        peer.destroy_node()
