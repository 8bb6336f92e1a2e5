"""kroco-policy: runs a learned force policy (force-domain LfD paper, Secs. 2-5) live.

Subscribes to `wrench` and `pose` (the sensor pose, for the payload compensation);
publishes `joint_velocity_commands` (std_msgs/Float64MultiArray, one velocity per arm
joint, as ros2_control's velocity controllers take them) within the model's velocity and
acceleration limits. The conditioned wrench the teacher's haptic device renders is
kroco-conditioner's (nodes/conditioner.py, with this model's conditioning): one
publisher per topic. It commands zero velocities, with one rate-limited warning saying
why, while the wrench stream has stopped (`input_timeout_s`), is NaN, is in another frame
than the model was trained in, or does not fit the model; it resumes on valid input. An
`abort` (std_msgs/String, the reason; docs/contract.md "Commanding the arm") makes it
command zero at once, log the reason, and command zero from then on until it is started
again. At the end it reports the commands published, at INFO through `<node>.report`
(nodes/runner.py).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String

from kroco_ros.core.policy.force_policy import ForcePolicy, PolicyError, PolicyRunner
from kroco_ros.messages.convert import time_to_ns
from kroco_ros.messages.topics import ABORT, JOINT_VELOCITY_COMMANDS, POSE, WRENCH
from kroco_ros.nodes.params import PolicyParams, declare
from kroco_ros.nodes.runner import report_logger, run_node
from kroco_ros.nodes.warn import WarningLimiter


class PolicyNode(Node):
    def __init__(self, **kwargs):
        super().__init__('kroco_policy', **kwargs)
        params = declare(self, PolicyParams)  # nodes/params.py
        path = params.model_path
        if not path:
            raise ValueError('no model: set the parameter model_path (kroco policy train)')
        # The sensor's reading with the payload alone at rest at the first pose (six numbers,
        # base frame), from which the bias follows; otherwise the sensor counts as zeroed
        # with nothing mounted (bias 0).
        tare = list(params.tare)
        self.timeout_s = params.input_timeout_s
        self.limiter = WarningLimiter(self.get_logger())
        try:
            self.policy = ForcePolicy.load(path)
        except PolicyError as e:
            raise ValueError(str(e)) from None
        self.frame = str(self.policy.meta.get('wrench_frame', 'base'))
        self.tare = None if len(tare) != 6 else np.asarray(tare, float)
        self.runner: PolicyRunner | None = None
        self.pose: np.ndarray | None = None
        self.last_input_ns: int | None = None
        self.commands = 0
        self.aborted: str | None = None  # the reason of the abort that stopped it for good
        self.pub_cmd = self.create_publisher(Float64MultiArray, JOINT_VELOCITY_COMMANDS, 10)
        self.create_subscription(String, ABORT, self._on_abort, 10)
        # Deep queues, as the segmenter's: a node behind (a loaded machine) catches up on
        # every sample instead of conditioning a stream with holes in it.
        self.create_subscription(PoseStamped, POSE, self._on_pose, 1000)
        self.create_subscription(WrenchStamped, WRENCH, self._on_wrench, 1000)
        self.create_timer(self.timeout_s / 2, self._watchdog)
        self.get_logger().info(
            f'policy {path}: inputs {", ".join(self.policy.inputs)}, joints '
            f'{list(self.policy.joints)}, {self.policy.hmm.n_states} states'
        )

    def _on_pose(self, msg: PoseStamped) -> None:
        pp, po = msg.pose.position, msg.pose.orientation
        self.pose = np.array([pp.x, pp.y, pp.z, po.x, po.y, po.z, po.w])

    def _on_abort(self, msg: String) -> None:
        first = self.aborted is None
        self.aborted = msg.data
        if self.runner is not None:
            self.runner.out[:] = 0.0
            self.runner.gmr.reset()
        self._publish(np.zeros(self.policy.n_joints))  # at once, not ramped down
        if first:
            self.get_logger().warning(f'abort: {msg.data!r}: commanding zero until restarted')
        else:
            self.get_logger().info(f'abort again: {msg.data!r}')

    def _on_wrench(self, msg: WrenchStamped) -> None:
        if self.aborted is not None:
            self._publish(np.zeros(self.policy.n_joints))
            return
        w = msg.wrench
        wrench = np.array([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])
        self.last_input_ns = self.get_clock().now().nanoseconds
        if msg.header.frame_id and msg.header.frame_id != self.frame:
            self.limiter.warn(
                'frame',
                f'wrench in frame {msg.header.frame_id!r}, the model was trained on '
                f'{self.frame!r}: commanding zero',
            )
            self._publish(np.zeros(self.policy.n_joints))
            return
        if self.pose is None:
            self.limiter.warn('pose', 'no pose yet (needed for the payload compensation)')
            self._publish(np.zeros(self.policy.n_joints))
            return
        if self.runner is None:
            self.runner = PolicyRunner(self.policy, self.tare, self.pose[3:])
        t = time_to_ns(msg.header.stamp) * 1e-9
        v = self.runner.step(t, wrench, self.pose)
        if self.runner.reason:
            self.limiter.warn('input', f'{self.runner.reason}: commanding zero')
        self._publish(v)

    def _watchdog(self) -> None:
        now = self.get_clock().now().nanoseconds
        if self.last_input_ns is None or now - self.last_input_ns < self.timeout_s * 1e9:
            return
        if self.runner is not None and np.any(self.runner.out != 0):
            self.limiter.warn(
                'timeout', f'no wrench for {self.timeout_s:g} s: commanding zero until it returns'
            )
        if self.runner is not None:
            self.runner.out[:] = 0.0
            self.runner.gmr.reset()
        self._publish(np.zeros(self.policy.n_joints))

    def _publish(self, v: np.ndarray) -> None:
        msg = Float64MultiArray()
        msg.data = [float(x) for x in v]
        self.pub_cmd.publish(msg)
        self.commands += 1

    def close(self) -> None:
        why = f'; stopped by an abort ({self.aborted!r})' if self.aborted is not None else ''
        report_logger(self).info(f'published {self.commands} joint velocity commands{why}')


def main(args=None) -> None:
    run_node('kroco-policy', PolicyNode, args=args)


if __name__ == '__main__':
    main()
