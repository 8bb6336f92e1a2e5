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

from kroco_ros.core.policy.force_policy import ForcePolicy, PolicyError, PolicyRunner, warm_up
from kroco_ros.core.poses import RecentPoses
from kroco_ros.messages.convert import decode_pose, decode_wrench_frame
from kroco_ros.messages.topics import ABORT, JOINT_VELOCITY_COMMANDS, POSE, WRENCH
from kroco_ros.nodes.latency import Latency
from kroco_ros.nodes.params import PolicyParams, declare
from kroco_ros.nodes.runner import report_logger, run_node, spin_events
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
        # Before the command publisher exists (the ball-in-box driver starts its run once
        # it sees one): the first wrench is then answered at once, not 0.7 s later.
        warm_up(self.policy)
        self.frame = str(self.policy.meta.get('wrench_frame', 'base'))
        self.tare = None if len(tare) != 6 else np.asarray(tare, float)
        self.runner: PolicyRunner | None = None
        self.poses = RecentPoses()  # the pose of a wrench's own stamp, else the latest
        self.pose: np.ndarray | None = None  # the one the last wrench was conditioned on
        self.last_input_ns: int | None = None
        self.commands = 0
        # What the report says of the stream: samples missing by the stamps (gaps of more
        # than one period of the model's rate), and how long after its stamp each wrench
        # was answered (the node's clock against the driver's: one machine, one clock).
        self.period_s = 1.0 / self.policy.conditioning.rate_hz
        self.received = self.skipped = 0
        self.last_stamp_s: float | None = None
        self.answer = Latency('command after its wrench stamp')
        self.aborted: str | None = None  # the reason of the abort that stopped it for good
        self.pub_cmd = self.create_publisher(Float64MultiArray, JOINT_VELOCITY_COMMANDS, 10)
        self.create_subscription(String, ABORT, self._on_abort, 10)
        # Deep queues, as the segmenter's: a node behind (a loaded machine) catches up on
        # every sample instead of conditioning a stream with holes in it. Raw CDR on the
        # EventsExecutor (main, nodes/runner.py spin_events), as the conditioner: a third
        # of the SingleThreadedExecutor's cost per message, so less of the cores the
        # driver's physics needs, and fewer samples answered late.
        self.create_subscription(PoseStamped, POSE, self._on_pose, 1000, raw=True)
        self.create_subscription(WrenchStamped, WRENCH, self._on_wrench, 1000, raw=True)
        self.create_timer(self.timeout_s / 2, self._watchdog)
        self.get_logger().info(
            f'policy {path}: inputs {", ".join(self.policy.inputs)}, joints '
            f'{list(self.policy.joints)}, {self.policy.hmm.n_states} states'
        )

    def _on_pose(self, buf: bytes) -> None:
        got = self.limiter.decoded(decode_pose, buf, 'pose')
        if got is None:
            return
        ns, p, q = got
        self.poses.add(ns, np.array(p + q))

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

    def _on_wrench(self, buf: bytes) -> None:
        if self.aborted is not None:
            self._publish(np.zeros(self.policy.n_joints))
            return
        got = self.limiter.decoded(decode_wrench_frame, buf, 'wrench')
        if got is None:  # as no wrench (the watchdog stops the arm)
            return
        ns, f, m, frame = got
        wrench = np.array(f + m)
        self.last_input_ns = self.get_clock().now().nanoseconds
        self.pose = self.poses.for_stamp(ns)
        if frame and frame != self.frame:
            self.limiter.warn(
                'frame',
                f'wrench in frame {frame!r}, the model was trained on '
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
        t = ns * 1e-9
        self._count(t)
        v = self.runner.step(t, wrench, self.pose)
        if self.runner.reason:
            self.limiter.warn('input', f'{self.runner.reason}: commanding zero')
        self._publish(v)
        self.answer.add(self.get_clock().now().nanoseconds * 1e-9 - t)

    def _count(self, t: float) -> None:
        self.received += 1
        if self.last_stamp_s is not None and t - self.last_stamp_s > 1.5 * self.period_s:
            self.skipped += round((t - self.last_stamp_s) / self.period_s) - 1
        self.last_stamp_s = t if self.last_stamp_s is None else max(t, self.last_stamp_s)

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
        report_logger(self).info(
            f'published {self.commands} joint velocity commands{why}; {self.received} '
            f'wrenches, {self.skipped} samples missing between their stamps; '
            f'{self.answer.summary()}'
        )


def main(args=None) -> None:
    run_node('kroco-policy', PolicyNode, args=args, spin=spin_events)


if __name__ == '__main__':
    main()
