"""The driver in the ball-in-box scene obeys the command interface (docs/contract.md
"Commanding the arm"): an abort stops a moving joint velocity command and ignores the next
ones for abort_hold_s; target_frame's orientation tilts the box there, and a joint
velocity command sent after it takes over (the latest command of either kind wins)."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')

from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from kroco_ros.core.geometry import axis_angle_quat, quat_mul, rotvec_between
from kroco_ros.nodes.driver import Driver
from support.rosutil import spin_until, wait_for_subscribers

HOLD_S = 1.0


class Box:
    def __init__(self, context):
        import rclpy

        # A hold of 1 s: what is checked within it stays within it on a loaded machine too.
        params = dict(
            scene='ballbox',
            start_delay_s=0.2,
            max_duration_s=30.0,
            ball_start=[0.0, 0.0],
            abort_hold_s=HOLD_S,
        )
        self.driver = Driver(
            context=context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
        )
        self.peer = rclpy.create_node('teleop', context=context)
        self.poses: list[PoseStamped] = []
        self.joints: list[JointState] = []
        self.peer.create_subscription(PoseStamped, 'pose', self.poses.append, 1000)
        self.peer.create_subscription(JointState, 'joint_states', self.joints.append, 1000)
        self.pub_v = self.peer.create_publisher(Float64MultiArray, 'joint_velocity_commands', 10)
        self.pub_target = self.peer.create_publisher(PoseStamped, 'target_frame', 10)
        self.pub_abort = self.peer.create_publisher(String, 'abort', 10)
        self.ex = SingleThreadedExecutor(context=context)
        self.ex.add_node(self.driver)
        self.ex.add_node(self.peer)
        assert wait_for_subscribers(self.ex, [self.pub_v, self.pub_target, self.pub_abort])
        assert spin_until(self.ex, lambda: len(self.joints) > 5, 20)

    def close(self) -> None:
        self.driver.close()
        self.ex.shutdown()
        self.driver.destroy_node()
        self.peer.destroy_node()

    def q(self) -> np.ndarray:
        return np.array(self.joints[-1].position)

    def orientation(self) -> np.ndarray:
        o = self.poses[-1].pose.orientation
        return np.array([o.x, o.y, o.z, o.w])

    def run(self, seconds: float, velocity=None) -> None:
        """Spin for `seconds` of simulated time (samples published, not the wall clock: a
        loaded machine slows the simulation), sending `velocity` (7,) at 50 Hz if given."""
        n = len(self.joints) + round(seconds * self.driver.ballbox.spec.sample_hz)
        deadline = time.monotonic() + 10 * seconds + 5
        while len(self.joints) < n:
            assert time.monotonic() < deadline
            if velocity is not None:
                self.pub_v.publish(Float64MultiArray(data=[float(v) for v in velocity]))
            t = time.monotonic() + 0.02
            while time.monotonic() < t and len(self.joints) < n:
                self.ex.spin_once(timeout_sec=0.005)


@pytest.fixture
def box(ros_context):
    b = Box(ros_context)
    try:
        yield b
    finally:
        b.close()


def test_abort_stops_a_moving_command_and_ignores_the_next_ones(box):
    v = np.zeros(7)
    v[5] = 0.4  # panda_joint6
    q0 = box.q()
    box.run(0.3, v)
    assert box.q()[5] - q0[5] > 0.05, 'moving'
    box.pub_abort.publish(String(data='test: the ball is about to fall'))
    aborted = time.monotonic()
    box.run(0.1, v)  # stopping within the acceleration limit (0.4 rad/s in 0.07 s)
    q_stop = box.q()
    box.run(0.3, v)  # still commanded, still within abort_hold_s
    assert abs(box.q()[5] - q_stop[5]) < 0.005
    assert abs(box.joints[-1].velocity[5]) < 0.02
    assert time.monotonic() - aborted < HOLD_S
    while time.monotonic() - aborted < HOLD_S:
        box.run(0.05, v)
    box.run(0.4, v)  # after the hold the commands move it again
    assert box.q()[5] - q_stop[5] > 0.05
    assert box.driver.ballbox.mailbox.aborts == 1


def test_target_frame_tilts_the_box_and_a_velocity_command_takes_over(box):
    q0 = box.q()
    # The hand turned 0.15 rad about its own z axis: what panda_joint7 alone does.
    goal = quat_mul(box.orientation(), axis_angle_quat(np.array([0.0, 0.0, 1.0]), 0.15))
    msg = PoseStamped()
    msg.header.frame_id = 'base'
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(x) for x in goal)
    box.pub_target.publish(msg)
    box.run(1.2)
    assert np.linalg.norm(rotvec_between(box.orientation(), goal)) < 0.01
    dq = box.q() - q0
    assert abs(abs(dq[6]) - 0.15) < 0.01 and abs(dq[5]) < 0.01, dq
    assert box.driver.ballbox.tilted_samples > 10
    # A joint velocity command sent after the target wins over it ...
    v = np.zeros(7)
    v[5] = 0.4
    box.run(0.3, v)
    assert box.q()[5] - q0[5] > 0.05
    # ... and when it stops (command_timeout_s 0.1 s) the arm stops where it is: it
    # does not go back to the target.
    box.run(0.25)
    q1 = box.q()
    box.run(0.25)
    assert abs(box.q()[5] - q1[5]) < 0.005
    assert box.q()[5] - q0[5] > 0.05


def test_the_driver_runs_the_walls_task_with_the_hole_where_asked(ros_context):
    params = dict(scene='ballbox', task='walls', hole_wall=2, wait_for_graph_s=0.0)
    driver = Driver(
        context=ros_context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
    )
    try:
        spec = driver.ballbox.spec
        assert (spec.task, spec.hole_wall) == ('walls', 2)
        assert spec.mount == spec.walls_mount and spec.hole_width == spec.walls_hole_width
    finally:
        driver.close()
        driver.destroy_node()
