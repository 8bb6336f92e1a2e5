"""kroco-policy drives the simulated arm in the ball-in-box scene (driver scene:=ballbox),
and stops commanding motion on bad input."""

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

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


def test_the_policy_node_gets_the_ball_out_through_the_driver(ros_context, policy_path):
    driver = Driver(
        context=ros_context,
        parameter_overrides=[
            Parameter('scene', value='ballbox'),
            Parameter('ball_start', value=[-0.8, -0.8]),
            Parameter('start_delay_s', value=1.0),
            Parameter('max_duration_s', value=30.0),
        ],
    )
    policy = PolicyNode(
        context=ros_context, parameter_overrides=[Parameter('model_path', value=str(policy_path))]
    )
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(driver)
    ex.add_node(policy)
    try:
        assert spin_until(ex, driver.done.is_set, 90)
    finally:
        driver.close()
        policy.close()
        ex.shutdown()
        driver.destroy_node()
        policy.destroy_node()
    assert driver.ballbox.ball_out_s is not None, 'the ball stayed in the box'
    assert driver.ballbox.commanded_samples > 10
    assert policy.commands > 100


def test_the_policy_stops_on_nan_and_other_frames_and_resumes(ros_context, policy_path):
    import rclpy

    node = PolicyNode(
        context=ros_context, parameter_overrides=[Parameter('model_path', value=str(policy_path))]
    )
    peer = rclpy.create_node('peer', context=ros_context)
    got, cond = [], []
    peer.create_subscription(Float64MultiArray, 'joint_velocity_commands', got.append, 1000)
    peer.create_subscription(WrenchStamped, 'conditioned_wrench', cond.append, 1000)
    pub_w = peer.create_publisher(WrenchStamped, 'wrench', 100)
    pub_p = peer.create_publisher(PoseStamped, 'pose', 100)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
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
        assert wait_for_subscribers(ex, [pub_w, pub_p])
        send(60)
        moving = [np.asarray(m.data) for m in got[-10:]]
        assert any(np.any(v != 0) for v in moving), 'valid input: the policy moves'
        # The haptic channel: the box's weight compensated, the ball's remains.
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
    finally:
        ex.shutdown()
        node.destroy_node()
        peer.destroy_node()
