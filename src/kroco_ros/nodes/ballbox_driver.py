"""The driver's ball-in-box mode (`scene:=ballbox`): the arm executes joint velocity commands.

Steps the ball-in-box scene (kroco_ros.sim.ballbox.scene) in real time and publishes `wrench`
(the raw wrist sensor: box weight and inertia and the ball, bias and noise), `pose` (the
sensor point and orientation) and `joint_states` every sample. It executes the latest
`joint_velocity_commands` (std_msgs/Float64MultiArray, one velocity per arm joint) within
the scene's velocity, acceleration and range limits, and stops the arm (zero velocity)
when no command has arrived for `command_timeout_s`, as ros2_control's velocity
controllers do. Of the command interface (docs/contract.md "Commanding the arm",
nodes/commands.py) it follows `target_frame`'s orientation, the hand's (the frame `pose`
reports), tilting the box there through the strategy joints (sim/ballbox/tilt.py) within
the same limits; the latest command of either kind wins. An `abort` stops the arm (zero
velocity, the tilt target dropped) and every command is ignored for `abort_hold_s`. It
logs when the ball leaves the box; its final report (where the ball is, how long the arm
was commanded) goes through `<node>.report` (nodes/runner.py).
"""

from __future__ import annotations

import threading
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from kroco_ros.core.commanding import CommandLimits, CommandMailbox, clamp_pose
from kroco_ros.messages.convert import ns_to_time
from kroco_ros.messages.topics import (
    ABORT,
    JOINT_STATES,
    JOINT_VELOCITY_COMMANDS,
    POSE,
    TARGET_FRAME,
    WRENCH,
)
from kroco_ros.nodes.commands import CommandTopics
from kroco_ros.nodes.latency import Latency
from kroco_ros.nodes.params import BallBoxDriverParams, declare
from kroco_ros.nodes.runner import report_logger
from kroco_ros.nodes.simulation import SimulationThread
from kroco_ros.nodes.warn import WarningLimiter


class BallBoxDriving:
    """Owned by the Driver node in ball-in-box mode; `node.done` is set when it ends."""

    def __init__(self, node):
        from kroco_ros.sim.ballbox.scene import BallBox
        from kroco_ros.sim.ballbox.spec import load_spec
        from kroco_ros.sim.ballbox.tilt import tilt_velocity
        from kroco_ros.sim.robot import JOINT_NAMES

        self.node = node
        params = declare(node, BallBoxDriverParams)  # a bad ball_start: ValueError
        start = list(params.ball_start)
        self.command_timeout_s = params.command_timeout_s
        self.time_cap_s = params.max_duration_s
        self.after_out_s = params.after_out_s
        self.frame_id = params.frame_id
        node.exit_when_done = params.exit_when_done
        self.start_delay_s = params.start_delay_s
        self.wait_for_graph_s = params.wait_for_graph_s
        self.spec = load_spec()
        if params.task == 'walls':  # otherwise the file's task (and its hole_wall)
            from kroco_ros.sim.ballbox import walls

            self.spec = walls.scene(self.spec, params.hole_wall)
        elif params.task == 'corner' and self.spec.task != 'corner':
            raise ValueError("parameter task = 'corner': sim/ballbox.yaml sets up 'walls'")
        self.sim = BallBox(self.spec, self.spec.start_xy(start), seed=params.seed)
        self.names = list(JOINT_NAMES[:7])
        self.limiter = WarningLimiter(node.get_logger())
        self.pub_wrench = node.create_publisher(WrenchStamped, WRENCH, 1000)
        self.pub_pose = node.create_publisher(PoseStamped, POSE, 1000)
        self.pub_joints = node.create_publisher(JointState, JOINT_STATES, 1000)
        self._lock = threading.Lock()
        self._cmd = np.zeros(7)
        self._cmd_at = -np.inf
        self._sample_at: float | None = None  # when the last sample was published
        self._published_at: float | None = None  # the last sample's, until a command came
        self.latency = Latency('first command after a sample')
        self.answered = self.late = 0  # samples executed with a command sent after / before
        node.create_subscription(Float64MultiArray, JOINT_VELOCITY_COMMANDS, self._on_command, 10)
        limits = CommandLimits(
            max_target_step_rad=params.max_target_step_rad,
            command_timeout_s=params.command_timeout_s,
            abort_hold_s=params.abort_hold_s,
        )
        self.mailbox = CommandMailbox(limits)
        self.commands = CommandTopics(
            node,
            self.mailbox,
            self.frame_id,
            self.limiter,
            topics=(TARGET_FRAME, ABORT),
            on_abort=self._on_abort,
        )
        self.tilted_samples = 0  # samples moved toward a target_frame
        self.ball_out_s: float | None = None
        self.t_s = 0.0  # simulated time of the last sample published
        self.commanded_samples = 0
        self.max_lag_s = 0.0  # how far the simulation fell behind real time at most
        self._tilt: tuple[np.ndarray, float] | None = None  # (orientation, when it came)
        self._tilt_velocity = tilt_velocity
        node.get_logger().info(
            f'ball in box ({self.spec.task} task'
            + (f', the hole in wall {self.spec.hole_wall}' if self.spec.task == 'walls' else '')
            + f'): ball at {start} (fractions of the free half-width), {self.spec.sample_hz:g} Hz'
        )
        self.thread = SimulationThread('ballbox', self._drive, node)
        self.thread.start()

    def _on_command(self, msg: Float64MultiArray) -> None:
        v = np.asarray(msg.data, dtype=float)
        if v.shape != (7,) or not np.all(np.isfinite(v)):
            self.limiter.warn(
                'command', f'joint_velocity_commands needs 7 finite values, got {list(v)}: stop'
            )
            v = np.zeros(7)
        if self.mailbox.holding():
            self.limiter.warn('command_hold', 'joint_velocity_commands ignored: aborted')
            return
        with self._lock:
            self._cmd = v
            self._cmd_at = now = time.monotonic()
            if self._published_at is not None:  # the first command since that sample
                self.latency.add(now - self._published_at)
                self._published_at = None

    def _on_abort(self, reason: str) -> None:
        with self._lock:  # the velocity command dropped; the mailbox dropped the target
            self._cmd = np.zeros(7)
            self._cmd_at = -np.inf

    def _velocity(self, sample, seen: list[int]) -> tuple[np.ndarray, bool]:
        """The joint velocity to execute this sample, and whether it came from a
        target_frame: the latest command of either kind (`seen`: the target and abort
        numbers taken; `self._tilt` the orientation being tilted to)."""
        cmds = self.mailbox.read()
        if cmds.abort_seq != seen[1]:
            seen[:] = [cmds.target_seq, cmds.abort_seq]
            self._tilt = None
        elif cmds.target_seq != seen[0] and cmds.target is not None:
            seen[0] = cmds.target_seq
            pos = np.asarray(sample.position)
            _, q, clamped = clamp_pose(
                pos,
                cmds.target[1],
                pos,
                sample.orientation,
                1.0,
                self.mailbox.limits.max_target_step_rad,
            )
            if clamped:
                self.limiter.warn(
                    'target_step',
                    f'target_frame turned more than {self.mailbox.limits.max_target_step_rad:g} '
                    'rad from the hand: turned that far',
                )
            self._tilt = (q, cmds.target_at)
        with self._lock:
            now = time.monotonic()
            fresh = now - self._cmd_at < self.command_timeout_s
            cmd = self._cmd.copy() if fresh else np.zeros(7)
            cmd_at = self._cmd_at
            if fresh and self._sample_at is not None:
                answered = cmd_at >= self._sample_at
                self.answered += answered
                self.late += not answered
        if self._tilt is not None and self._tilt[1] > cmd_at:
            return self._tilt_velocity(
                self.sim, self._tilt[0], sample.orientation, sample.joint_position
            ), True
        return cmd, False

    def _wait_for_commander(self) -> None:
        """Until a policy or a teleoperation bridge is there (it publishes commands; a
        policy creates its publisher once its model is loaded), up to wait_for_graph_s: the
        run's clock starts with it, not before (a policy still loading saw the first 0.4 s
        of the task as a stamp gap)."""
        node = self.node
        deadline = time.monotonic() + self.wait_for_graph_s
        while time.monotonic() < deadline and not self.thread.stopping.is_set():
            if any(node.count_publishers(t) for t in (JOINT_VELOCITY_COMMANDS, TARGET_FRAME)):
                return
            time.sleep(0.05)
        if self.wait_for_graph_s > 0 and not self.thread.stopping.is_set():
            node.get_logger().warning(
                f'nothing commands the arm after {self.wait_for_graph_s:g} s; starting anyway'
            )

    def _drive(self) -> None:
        self._wait_for_commander()
        time.sleep(self.start_delay_s)  # let subscribers discover us before sample 0
        node = self.node
        dt = self.sim.dt
        t0_ns = node.get_clock().now().nanoseconds
        wall0 = time.perf_counter()
        wrench, pose, js = WrenchStamped(), PoseStamped(), JointState()
        for m in (wrench, pose, js):
            m.header.frame_id = self.frame_id
        js.name = self.names
        sample = self.sim.read()
        k = 0
        seen = [0, 0]  # the target and abort numbers taken
        while not self.thread.stopping.is_set() and sample.t < self.time_cap_s:
            stamp = ns_to_time(t0_ns + round(sample.t * 1e9))
            wrench.header.stamp = pose.header.stamp = js.header.stamp = stamp
            w = wrench.wrench
            f, m = sample.force, sample.torque
            w.force.x, w.force.y, w.force.z = (float(x) for x in f)
            w.torque.x, w.torque.y, w.torque.z = (float(x) for x in m)
            pp, po = pose.pose.position, pose.pose.orientation
            pp.x, pp.y, pp.z = (float(x) for x in sample.position)
            po.x, po.y, po.z, po.w = (float(x) for x in sample.orientation)
            js.position = [float(x) for x in sample.joint_position]
            js.velocity = [float(x) for x in sample.joint_velocity]
            # The pose first: a node that conditions the wrench on the latest pose (the
            # policy, the conditioner) then has this sample's, not the one before.
            with self._lock:
                self._sample_at = self._published_at = time.monotonic()
            published = time.perf_counter()
            self.pub_pose.publish(pose)
            self.pub_wrench.publish(wrench)
            self.pub_joints.publish(js)
            self.t_s = sample.t
            if sample.out and self.ball_out_s is None:
                self.ball_out_s = sample.t
                node.get_logger().info(f'the ball is out of the box after {sample.t:.2f} s')
            if self.ball_out_s is not None and sample.t - self.ball_out_s >= self.after_out_s:
                break
            # The period out first, then the latest command over the next: a command sent
            # in answer to this sample is executed from the next step on, as a real arm's
            # controller (at 1 kHz) takes up a command within a millisecond of its coming.
            # Reading it right after publishing, as before, executed every command one
            # sample late by design: the answer to this sample could not be there yet.
            # Behind real time (a loaded machine), it catches up at most at twice the
            # rate: each sample still leaves its commander half a period to answer,
            # where stepping on at once executed older commands on most steps (load 5-8).
            k += 1
            now = time.perf_counter()
            self.max_lag_s = max(self.max_lag_s, now - (wall0 + k * dt))
            ahead = max(wall0 + k * dt, published + dt / 2) - now
            if ahead > 0:
                time.sleep(ahead)
            cmd, tilting = self._velocity(sample, seen)
            moving = bool(np.any(cmd != 0))
            self.commanded_samples += moving
            self.tilted_samples += moving and tilting
            sample = self.sim.step(cmd)

    def close(self) -> None:
        self.thread.stop()
        self.sim.close()
        where = (
            f'out of the box after {self.ball_out_s:.2f} s'
            if self.ball_out_s is not None
            else f'still in the box after {self.t_s:.1f} s'
        )
        report_logger(self.node).info(
            f'the ball is {where}; {self.commanded_samples} samples moved by a command '
            f'({self.tilted_samples} toward a target_frame), {self.mailbox.aborts} aborts; '
            f'{self.answered} steps executed a command sent after the sample before them, '
            f'{self.late} an older one; {self.latency.summary()}; behind real time at most '
            f'{max(self.max_lag_s, 0.0) * 1e3:.0f} ms'
        )
