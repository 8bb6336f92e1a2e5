"""kroco-driver: the simulated robot under kinesthetic teaching.

Steps the PyBullet teaching session (kroco_ros.sim.teaching) in real time and publishes what a
real wrist-sensed, torque-controlled arm would: `wrench`, `pose` and `gripper` with one
shared stamp per sample, `joint_states`, and one `annotations` message per demonstrated
skill (the scripted teacher's ground truth). With `teacher:=none` there is no scripted
teacher: the arm stands in one scene and follows the command interface (`target_frame`,
`target_wrench`, `gripper_command`, `abort`: nodes/commands.py, sim/teaching/commanded.py),
publishing the same topics, no annotations. Its final report (samples published, times it
fell behind real time) is logged by `close()` through `<node>.report` (nodes/runner.py).
"""

from __future__ import annotations

import gc
import math
import threading
import time

import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState

from kroco_msgs.msg import GripperState, SkillAnnotation
from kroco_ros.messages.convert import SensorEncoder, ns_to_time
from kroco_ros.messages.topics import (
    ANNOTATIONS,
    CONTACT_WINDOWS,
    FINGER_JOINT_STATES,
    GRIPPER,
    JOINT_STATES,
    POSE,
    WRENCH,
)
from kroco_ros.nodes.commands import ALL as COMMAND_TOPICS
from kroco_ros.nodes.commands import CommandTopics
from kroco_ros.nodes.params import (
    COMMAND_LIMITS,
    DriverSceneParams,
    TeachingDriverParams,
    declare,
)
from kroco_ros.nodes.runner import realtime_priority, report_logger, run_node
from kroco_ros.nodes.simulation import SimulationThread
from kroco_ros.nodes.warn import WarningLimiter


class Driver(Node):
    def __init__(self, **kwargs):
        super().__init__('kroco_driver', **kwargs)
        self.done = threading.Event()
        self.ballbox = None
        if declare(self, DriverSceneParams).scene == 'ballbox':  # nodes/params.py
            # The ball-in-box task: the arm executes joint_velocity_commands instead.
            from kroco_ros.nodes.ballbox_driver import BallBoxDriving

            self.ballbox = BallBoxDriving(self)
            return
        params = declare(self, TeachingDriverParams)  # a bad sensor_style: ValueError
        self.rate_hz = params.rate_hz
        self.joint_state_rate_hz = params.joint_state_rate_hz
        skills = list(params.skills)
        seed = params.seed
        repeat = params.repeat
        self.frame_id = params.frame_id
        self.realtime = params.realtime
        self.start_delay_s = params.start_delay_s
        # Wait (up to wait_for_graph_s) until the segmenter listens to the sensor topics and
        # the classifier to the windows, so the first demonstration is not lost to a node
        # that is still starting. 0: start at once.
        self.wait_for_graph_s = params.wait_for_graph_s
        self.exit_when_done = params.exit_when_done
        self.max_duration_s = params.max_duration_s  # 0: no limit
        # 'real_arm': publish as real drivers do (sim/teaching/real_arm.py, profile sim).
        from kroco_ros.sim.teaching.real_arm import RealArmStyle

        self.style = RealArmStyle(seed=seed) if params.sensor_style == 'real_arm' else None

        self.commands: CommandTopics | None = None
        if params.teacher == 'none':
            # No scripted teacher: the arm follows the command interface (nodes/commands.py).
            self.session, self.commands = self._commanded(params)
        else:
            from kroco_ros.sim.teaching import TeachingSession  # PyBullet import is slow

            self.session = TeachingSession(
                skills=skills, rate_hz=self.rate_hz, seed=seed, repeat=repeat
            )
        self.pub_wrench = self.create_publisher(WrenchStamped, WRENCH, 1000)
        self.pub_pose = self.create_publisher(PoseStamped, POSE, 1000)
        self.pub_gripper = self.create_publisher(GripperState, GRIPPER, 1000)
        self.pub_joints = self.create_publisher(JointState, JOINT_STATES, 10)
        self.pub_annotation = self.create_publisher(SkillAnnotation, ANNOTATIONS, 10)
        if self.style is not None:
            self.pub_fingers = self.create_publisher(JointState, FINGER_JOINT_STATES, 100)
        self.published = 0
        self.stalls = 0  # times the simulation fell more than one period behind
        self.max_lag_s = 0.0
        self.paused_s = 0.0  # simulated clock paused while a demonstration's scene was built
        self.priority = 'not real time'
        self.thread = SimulationThread('teaching', self._teach, self)
        self.thread.start()
        if self.commands is not None:
            self.get_logger().info(
                f'commanded: {params.tool} over {params.environment} at {self.rate_hz:g} Hz, '
                f'following {", ".join(COMMAND_TOPICS)}'
            )
            return
        self.get_logger().info(
            f'teaching {", ".join(skills)} at {self.rate_hz:g} Hz (seed {seed}'
            f'{", repeating" if repeat else ""})'
        )

    def _commanded(self, params: TeachingDriverParams):
        """The scene the command interface moves (sim/teaching/commanded.py)."""
        from kroco_ros.core.commanding import CommandLimits, CommandMailbox
        from kroco_ros.sim.teaching.commanded import CommandedSession

        limits = CommandLimits(**{k: getattr(params, k) for k in COMMAND_LIMITS})
        mailbox = CommandMailbox(limits)
        self.limiter = WarningLimiter(self.get_logger())
        session = CommandedSession(
            mailbox, params.environment, params.tool, self.rate_hz, params.seed, self.limiter.warn
        )
        change = _scene_change(params)
        if change is not None:
            from kroco_ros.sim.teaching.execute import change_scene

            change_scene(session, change)
            self.get_logger().info(f'the environment {change.describe()}')
        held = 'refused: the tool is fixed in the simulated hand' if session.tool.held else None
        topics = CommandTopics(self, mailbox, self.frame_id, self.limiter, gripper_refusal=held)
        return session, topics

    def _wait_for_graph(self) -> None:
        deadline = time.monotonic() + self.wait_for_graph_s
        gripper = GRIPPER if self.style is None else FINGER_JOINT_STATES
        topics = (WRENCH, POSE, gripper, CONTACT_WINDOWS)
        while time.monotonic() < deadline and not self.thread.stopping.is_set():
            missing = [t for t in topics if self.count_subscribers(t) == 0]
            if not missing:
                return
            time.sleep(0.05)
        if self.wait_for_graph_s > 0:
            self.get_logger().warning(
                f'nobody subscribes to {", ".join(missing)} after {self.wait_for_graph_s:g} s; '
                'teaching anyway'
            )

    def _teach(self) -> None:
        self._wait_for_graph()
        time.sleep(self.start_delay_s)  # let subscribers discover us before sample 0
        if self.realtime:
            self.priority = realtime_priority()
            self.get_logger().info(f'simulation thread: {self.priority}')
            gc.freeze()  # what the scene made: no pauses of the collector going through it
        dt = 1.0 / self.rate_hz
        dt_ns = round(dt * 1e9)
        js_every = max(1, round(self.rate_hz / max(self.joint_state_rate_hz, 1e-9)))
        t0_ns = self.get_clock().now().nanoseconds
        wall0 = time.perf_counter()
        wrench, pose, js = WrenchStamped(), PoseStamped(), JointState()
        for m in (wrench, pose, js):
            m.header.frame_id = self.frame_id
        js.name = list(self.session.joint_names)
        raw = SensorEncoder(self.frame_id)  # our own stream: CDR bytes, no message objects
        k = 0
        behind = False
        last_step = wall0
        limit = self.max_duration_s if self.max_duration_s > 0 else float('inf')
        while not self.thread.stopping.is_set() and not self.session.done:
            sample, annotation = self.session.step()
            if sample.t > limit:
                break
            stamp_ns = t0_ns + round(sample.t * 1e9)
            if self.style is None:
                x, o = sample.position, sample.orientation
                self.pub_wrench.publish(raw.wrench(stamp_ns, sample.force, sample.torque))
                self.pub_gripper.publish(
                    raw.gripper(stamp_ns, float(sample.gripper_width), int(sample.grasp_status))
                )
                self.pub_pose.publish(raw.pose(stamp_ns, x, o))
            else:
                stamp = ns_to_time(stamp_ns)
                wrench.header.stamp = pose.header.stamp = stamp
                pp, po = pose.pose.position, pose.pose.orientation
                x, o = sample.position, sample.orientation
                pp.x, pp.y, pp.z = float(x[0]), float(x[1]), float(x[2])
                po.x, po.y, po.z, po.w = float(o[0]), float(o[1]), float(o[2]), float(o[3])
                self._publish_like_real_arm(k, stamp_ns, sample, wrench, pose)
            if k % js_every == 0:
                js.header.stamp = ns_to_time(stamp_ns)
                js.position = [float(v) for v in sample.joint_position]
                js.velocity = [float(v) for v in sample.joint_velocity]
                js.effort = [float(v) for v in sample.joint_effort]
                self.pub_joints.publish(js)
            if annotation is not None:
                self._annotate(annotation, t0_ns)
            k += 1
            self.published = k
            if not self.realtime:
                continue
            now = time.perf_counter()
            ahead = (wall0 + k * dt) - now
            if annotation is not None and ahead < -dt:
                # The step that ended a demonstration built the next one's scene (60-80
                # ms of PyBullet here): the simulated clock pauses for it, whole periods,
                # and the stamps go on from the wall clock. Nothing was being touched.
                skip = math.ceil(-ahead / dt)
                t0_ns += skip * dt_ns
                wall0 += skip * dt
                self.paused_s += skip * dt
                ahead += skip * dt
            # Behind after a stall (a busy core): catch up so stamps stay on the wall
            # clock, but at most at twice the rate, so the subscribers get no burst they
            # cannot take.
            if ahead > 0:
                time.sleep(ahead)
                behind = False
            else:
                self.max_lag_s = max(self.max_lag_s, -ahead)
                if ahead < -dt:
                    self.stalls += not behind
                    behind = True
                pause = last_step + dt / 2 - now
                if pause > 0:
                    time.sleep(pause)
            last_step = time.perf_counter()
        self.get_logger().info('teaching finished')

    def _publish_like_real_arm(self, k, stamp_ns, sample, wrench, pose) -> None:
        style = self.style
        assert style is not None  # called only in sensor_style real_arm
        f, m = style.wrench(sample.force, sample.torque, sample.orientation)
        w = wrench.wrench
        w.force.x, w.force.y, w.force.z = (float(v) for v in f)
        w.torque.x, w.torque.y, w.torque.z = (float(v) for v in m)
        wrench.header.frame_id = 'ft_sensor'
        self.pub_wrench.publish(wrench)
        if style.gripper_due(stamp_ns, getattr(self, '_fingers_ns', None)):
            self._fingers_ns = stamp_ns
            js = JointState()
            js.header.stamp = ns_to_time(stamp_ns)
            js.name = list(style.joints)
            js.position = style.finger_positions(sample.gripper_width)
            self.pub_fingers.publish(js)
        if style.pose_due(k):
            pose.header.stamp = ns_to_time(style.pose_stamp(stamp_ns))
            self.pub_pose.publish(pose)

    def _annotate(self, a, t0_ns: int) -> None:
        msg = SkillAnnotation()
        msg.header.stamp = ns_to_time(t0_ns + round(a.end * 1e9))
        msg.header.frame_id = self.frame_id
        msg.demo_id = int(a.demo_id)
        msg.skill = a.skill
        msg.start = ns_to_time(t0_ns + round(a.start * 1e9))
        msg.end = ns_to_time(t0_ns + round(a.end * 1e9))
        msg.tool = a.tool
        msg.environment = a.environment
        self.pub_annotation.publish(msg)
        self.get_logger().info(
            f'demonstrated {a.skill} (demo {a.demo_id}, {a.tool} on '
            f'{a.environment}, {a.end - a.start:.2f} s of contact)'
        )

    def close(self) -> None:
        if self.ballbox is not None:
            self.ballbox.close()
            return
        self.thread.stop()
        self.session.close()
        commanded = ''
        if self.commands is not None:
            box = self.commands.mailbox
            commanded = (
                f'; {self.commands.received} commands received, {box.refused} refused, '
                f'{box.aborts} aborts'
            )
        report_logger(self).info(
            f'published {self.published} samples on wrench, pose and gripper; fell behind '
            f'real time {self.stalls} times, at most by {self.max_lag_s * 1e3:.1f} ms; paused '
            f'{self.paused_s:.2f} s for new scenes; {self.priority}{commanded}'
        )


def _scene_change(params: TeachingDriverParams):
    """The environment_* parameters as a SceneChange (sim/teaching/execute.py); None when
    they leave the scene as it is."""
    from kroco_ros.sim.teaching.execute import SceneChange

    change = SceneChange(
        tuple(params.environment_offset),  # type: ignore[arg-type]
        params.environment_yaw_deg,
        params.environment_tilt_deg,
        params.environment_friction or None,
        params.environment_stiffness or None,
    )
    return None if change == SceneChange() else change


def _spin(node: Driver) -> None:
    if getattr(node, 'realtime', False):
        # This thread holds the GIL whenever its executor runs Python (a timer, a
        # parameter service); preempted by another process meanwhile, it would hold up
        # the simulation thread too (priority inversion): the same priority for both.
        realtime_priority()
    while rclpy.ok() and not (node.exit_when_done and node.done.is_set()):
        rclpy.spin_once(node, timeout_sec=0.1)
    if node.exit_when_done:
        # The last messages delivered before the process ends: every publisher is reliable.
        for pub in node.publishers:
            pub.wait_for_all_acked(Duration(seconds=2.0))


def main(args=None) -> None:
    run_node('kroco-driver', Driver, args=args, spin=_spin)  # ValueError: e.g. an unknown skill


if __name__ == '__main__':
    main()
