"""kroco-teleop tilts the ball-in-box from a joystick's sensor_msgs/Joy stream, and with no
Joy message for its timeout it commands zero once and then stays silent (issue 24 item 5,
docs/policy.md "Teleoperation")."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')

from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Float64MultiArray

from kroco_ros.nodes.driver import Driver
from kroco_ros.nodes.teleop import TeleopNode
from support.rosutil import spin_until, wait_for_subscribers

TIMEOUT_S = 0.15


def test_a_joy_stream_tilts_the_box_and_no_joy_stops_it_within_the_timeout(ros_context):
    import rclpy

    params = dict(scene='ballbox', start_delay_s=0.2, max_duration_s=30.0, ball_start=[0.0, 0.0])
    driver = Driver(
        context=ros_context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
    )
    teleop = TeleopNode(
        context=ros_context, parameter_overrides=[Parameter('input_timeout_s', value=TIMEOUT_S)]
    )
    device = rclpy.create_node('joystick', context=ros_context)
    joints: list[JointState] = []
    commands: list[tuple[float, list[float]]] = []
    device.create_subscription(JointState, 'joint_states', joints.append, 1000)
    device.create_subscription(
        Float64MultiArray,
        'joint_velocity_commands',
        lambda m: commands.append((time.monotonic(), list(m.data))),
        1000,
    )
    pub = device.create_publisher(Joy, 'joy', 10)
    ex = SingleThreadedExecutor(context=ros_context)
    for n in (driver, teleop, device):
        ex.add_node(n)
    try:
        assert wait_for_subscribers(ex, [pub])
        assert spin_until(ex, lambda: len(joints) > 5, 20)
        q0 = np.array(joints[-1].position)
        # The left stick pushed full forward (axis 1): panda_joint6 at +0.5 rad/s, 50 Hz.
        n0 = len(joints)
        deadline = time.monotonic() + 20
        while len(joints) < n0 + 60:  # half a second of simulated time
            assert time.monotonic() < deadline
            pub.publish(Joy(axes=[0.0, 1.0], buttons=[]))
            spin_until(ex, lambda: False, 0.02)
        q1 = np.array(joints[-1].position)
        assert q1[5] - q0[5] > 0.1, 'panda_joint6 tilted by the stick'
        assert abs(q1[6] - q0[6]) < 1e-3 and np.allclose(q1[:5], q0[:5], atol=1e-3)
        assert commands and commands[-1][1][5] == pytest.approx(0.5)
        # The stick's stream stops: zero within the timeout (and the timer's period), once.
        last_joy = time.monotonic()
        assert spin_until(ex, lambda: not any(commands[-1][1]), 2.0)
        stopped = next(t for t, v in reversed(commands) if any(v))
        zero_at = next(t for t, v in commands if t > stopped and not any(v))
        assert zero_at - last_joy < TIMEOUT_S + 0.1
        n = len(commands)
        spin_until(ex, lambda: False, 0.5)
        assert len(commands) == n, 'silent after the zero: no fight with another commander'
        assert spin_until(ex, lambda: abs(joints[-1].velocity[5]) < 1e-2, 5.0), 'the arm stops'
    finally:
        driver.close()
        ex.shutdown()
        for n in (driver, teleop, device):
            n.destroy_node()
