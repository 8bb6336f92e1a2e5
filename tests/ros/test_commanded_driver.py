"""The driver with no scripted teacher (`teacher:=none`) follows the command interface
(docs/contract.md "Commanding the arm"): a target is reached, a pressing wrench reads back
on `wrench`, the limits hold (force, step, timeout, NaN, frame), an abort holds the pose
and drops what is sent right after it, the gripper moves to its command."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray, String

from kroco_msgs.msg import GripperState
from kroco_ros.nodes.driver import Driver
from support.rosutil import spin_until, wait_for_subscribers

RATE_HZ = 250.0


class Arm:
    """A commanded driver and a peer node that commands it and keeps what it publishes."""

    def __init__(self, context, **params):
        import rclpy

        base = dict(teacher='none', start_delay_s=0.2, rate_hz=RATE_HZ)
        base.update(params)
        self.driver = Driver(
            context=context, parameter_overrides=[Parameter(k, value=v) for k, v in base.items()]
        )
        self.peer = rclpy.create_node('commander', context=context)
        self.poses: list[PoseStamped] = []
        self.wrenches: list[WrenchStamped] = []
        self.grippers: list[GripperState] = []
        self.peer.create_subscription(PoseStamped, 'pose', self.poses.append, 1000)
        self.peer.create_subscription(WrenchStamped, 'wrench', self.wrenches.append, 1000)
        self.peer.create_subscription(GripperState, 'gripper', self.grippers.append, 1000)
        self.pub_target = self.peer.create_publisher(PoseStamped, 'target_frame', 10)
        self.pub_wrench = self.peer.create_publisher(WrenchStamped, 'target_wrench', 10)
        self.pub_gripper = self.peer.create_publisher(Float64MultiArray, 'gripper_command', 10)
        self.pub_abort = self.peer.create_publisher(String, 'abort', 10)
        self.ex = SingleThreadedExecutor(context=context)
        self.ex.add_node(self.driver)
        self.ex.add_node(self.peer)
        pubs = [self.pub_target, self.pub_wrench, self.pub_gripper, self.pub_abort]
        assert wait_for_subscribers(self.ex, pubs)
        assert spin_until(self.ex, lambda: len(self.poses) > 5, 20)

    def close(self) -> None:
        self.driver.close()
        self.ex.shutdown()
        self.driver.destroy_node()
        self.peer.destroy_node()

    def spin(self, seconds: float) -> None:
        """Spin until `seconds` more of simulated time have been published (a loaded
        machine slows the simulation down: the samples, not the wall clock, count)."""
        n = len(self.poses) + round(seconds * RATE_HZ)
        assert spin_until(self.ex, lambda: len(self.poses) >= n, 10 * seconds + 5)

    def tcp(self) -> tuple[np.ndarray, np.ndarray]:
        p = self.poses[-1].pose
        return (
            np.array([p.position.x, p.position.y, p.position.z]),
            np.array([p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]),
        )

    def force(self) -> np.ndarray:
        f = self.wrenches[-1].wrench.force
        return np.array([f.x, f.y, f.z])

    def mean_force(self, n: int = 25) -> np.ndarray:
        return np.mean(
            [[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for m in self.wrenches[-n:]],
            axis=0,
        )

    def target(
        self, position, orientation, frame: str = 'base', stamp_ns: int | None = None
    ) -> None:
        msg = PoseStamped()
        msg.header.frame_id = frame
        ns = self.peer.get_clock().now().nanoseconds if stamp_ns is None else stamp_ns
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(ns), 1_000_000_000)
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in position)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in orientation)
        self.pub_target.publish(msg)

    def wrench(self, force, torque=(0.0, 0.0, 0.0)) -> None:
        msg = WrenchStamped()
        msg.header.frame_id = 'base'
        msg.header.stamp = self.peer.get_clock().now().to_msg()
        w = msg.wrench
        w.force.x, w.force.y, w.force.z = (float(v) for v in force)
        w.torque.x, w.torque.y, w.torque.z = (float(v) for v in torque)
        self.pub_wrench.publish(msg)

    def follow(self, seconds: float, force, down: float = 0.0) -> None:
        """Force control along z for `seconds`: the target follows the tool (`down` m
        below it), the wrench is sent with it, at 100 Hz."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            p, o = self.tcp()
            self.target(p - [0.0, 0.0, down], o)
            self.wrench(force)
            self.spin(0.01)

    def descend_to_contact(self) -> None:
        """Down to the table in 5 mm steps until the wrist feels it."""
        p0, o = self.tcp()
        z = p0[2]
        for _ in range(60):
            z -= 0.005
            self.target([p0[0], p0[1], z], o)
            self.spin(0.03)
            if self.force()[2] > 1.0:
                return
        raise AssertionError(f'no contact down to z {self.tcp()[0][2]:.3f}')


@pytest.fixture
def arm(ros_context):
    a = Arm(ros_context)
    try:
        yield a
    finally:
        a.close()


def test_a_target_is_reached_and_a_far_or_bad_one_is_not_followed(arm):
    p0, o0 = arm.tcp()
    goal = p0 + [0.03, -0.01, 0.0]  # 3.2 cm away
    arm.target(goal, o0)
    arm.spin(1.0)
    assert np.linalg.norm(arm.tcp()[0] - goal) < 0.002
    # A NaN target and one in another frame are refused; the last target holds.
    arm.target([np.nan, 0.0, 0.3], o0)
    arm.target(goal + [0.0, 0.0, 0.02], o0, frame='tool0')
    arm.spin(0.3)
    assert np.linalg.norm(arm.tcp()[0] - goal) < 0.002
    assert arm.driver.commands.mailbox.refused == 2
    # A target 40 cm up is moved to 5 cm from the tool: the tool never gets farther.
    start = len(arm.poses)
    arm.target(goal + [0.0, 0.0, 0.4], o0)
    arm.spin(1.0)
    z = [m.pose.position.z for m in arm.poses[start:]]
    assert max(z) < goal[2] + 0.05 + 0.01, 'the step limit held (the overshoot of a step aside)'
    assert abs(arm.tcp()[0][2] - (goal[2] + 0.05)) < 0.003
    assert arm.driver.limiter.total >= 3


def test_a_pressing_wrench_reads_back_limited_and_falls_to_zero(arm):
    arm.descend_to_contact()
    arm.follow(0.8, (0.0, 0.0, -20.0))
    f = arm.mean_force()
    assert f[2] == pytest.approx(20.0, rel=0.1), f  # the table's force on the robot: +z
    assert np.hypot(f[0], f[1]) < 2.0
    # 100 N asked: 40 N given.
    arm.follow(0.8, (0.0, 0.0, -100.0))
    f = arm.mean_force()
    assert f[2] == pytest.approx(40.0, rel=0.1), f
    # Nothing more sent: after command_timeout_s (0.1 s) the target wrench is gone; the
    # spring alone presses the little it holds the target below the surface.
    # The timeout is on the wall clock, and a driver catching up after falling behind
    # publishes 0.3 s of samples in less (seen in CI: 0.2499 s): spin on until both passed.
    t_stop = time.monotonic()
    arm.spin(0.3)
    while time.monotonic() - t_stop < 0.3:
        arm.spin(0.05)
    assert arm.mean_force(10)[2] < 2.0, arm.mean_force(10)


def test_abort_holds_the_pose_and_ignores_what_comes_right_after(arm):
    p0, o0 = arm.tcp()
    arm.target(p0 + [0.0, 0.05, 0.0], o0)  # 5 cm sideways
    arm.spin(0.1)  # on its way
    arm.pub_abort.publish(String(data='test: stop'))
    arm.spin(0.02)
    arm.target(p0 + [0.0, -0.05, 0.0], o0)  # sent 20 ms after the abort
    arm.spin(0.2)
    held, _ = arm.tcp()
    arm.spin(0.25)
    assert np.linalg.norm(arm.tcp()[0] - held) < 0.003, 'held where the abort found it'
    assert held[1] > p0[1] + 0.005, 'stopped on the way there, not gone back'
    assert arm.driver.commands.mailbox.aborts == 1
    # After the hold a command stamped before the abort is ignored, a new one followed.
    arm.spin(0.2)
    arm.target(p0, o0, stamp_ns=arm.peer.get_clock().now().nanoseconds - 2_000_000_000)
    arm.spin(0.3)
    assert np.linalg.norm(arm.tcp()[0] - held) < 0.003
    arm.target(p0, o0)
    arm.spin(1.0)
    assert np.linalg.norm(arm.tcp()[0] - p0) < 0.002


def test_the_gripper_goes_to_its_command(arm):
    assert arm.grippers[-1].width == pytest.approx(1.0, abs=0.02)  # the bare gripper: closed
    arm.pub_gripper.publish(Float64MultiArray(data=[0.5]))
    arm.spin(0.8)
    assert arm.grippers[-1].width == pytest.approx(0.5, abs=0.03)
    arm.pub_gripper.publish(Float64MultiArray(data=[1.0]))
    arm.spin(0.8)
    assert arm.grippers[-1].width == pytest.approx(1.0, abs=0.03)
    arm.pub_gripper.publish(Float64MultiArray(data=[1.5]))  # refused
    arm.pub_gripper.publish(Float64MultiArray(data=[0.0, 1.0]))  # refused
    arm.spin(0.3)
    assert arm.grippers[-1].width == pytest.approx(1.0, abs=0.03)
    assert arm.driver.commands.mailbox.refused == 1  # the pair is refused before the mailbox
