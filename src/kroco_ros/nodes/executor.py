"""kroco-executor: runs a task program against the driver's command interface (issue 25;
docs/execution.md "The executor node", docs/contract.md "Commanding the arm").

Loads the program (`program_path`: `kroco instances --program`), subscribes `wrench`,
`pose` and `gripper` (raw CDR on the EventsExecutor, as the segmenter: the sensor topics
come at up to 1 kHz) and `abort`, and runs core/execution's ProgramRunner through
`LiveExecution` (core/execution/live.py), which waits for a wrench and a pose (and here
for a driver subscribing `target_frame`) before the first step, holds on bad or missing
input and stops on an abort. Per wrench sample it publishes `target_frame` and
`target_wrench` (the sample's stamp, in `frame_id`) and, in a gripper step,
`gripper_command` when the width changes. A hold is the latest good pose with no wrench.

Its queues are shallow (10): a node that falls behind acts on the newest samples rather
than working through a backlog of old ones; how far behind it was (the sample's stamp
against this node's clock when its command went out) is in the final status and report.

Progress: `execution_status` (std_msgs/String, one JSON object, reliable and transient
local, so a late subscriber gets the latest) on every change of state, step or phase,
and one log line per step. When the program ends: with `exit_when_done` (default) the
process ends, 0 when every step was done, 1 with one line (`kroco-executor: failed: step
3 (press): ...`) when one failed or an abort stopped it; without, it stays up and
commands nothing more. A program that does not load, or cannot run to its end (a skill
with no controller), is one line and exit 2 before anything moves.
"""

from __future__ import annotations

import json
import threading

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, String

from kroco_msgs.msg import GripperState
from kroco_ros.core.execution import Command, ProgramError, read_program
from kroco_ros.core.execution.live import LiveExecution, program_problems
from kroco_ros.messages.convert import (
    SensorEncoder,
    decode_gripper,
    decode_pose,
    decode_wrench_frame,
)
from kroco_ros.messages.topics import (
    ABORT,
    EXECUTION_STATUS,
    GRIPPER,
    GRIPPER_COMMAND,
    POSE,
    TARGET_FRAME,
    TARGET_WRENCH,
    WRENCH,
)
from kroco_ros.nodes.params import ExecutorParams, declare
from kroco_ros.nodes.runner import realtime_priority, report_logger, run_node, spin_events
from kroco_ros.nodes.warn import WarningLimiter

DEPTH = 10  # the sensor subscriptions' history: behind, the newest samples count
STATUS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


class ExecutorNode(Node):
    def __init__(self, **kwargs):
        super().__init__('kroco_executor', **kwargs)
        params = declare(self, ExecutorParams)  # nodes/params.py
        if not params.program_path:
            raise ValueError(
                'no program: set the parameter program_path (kroco instances --program)'
            )
        limits = params.limits()
        try:
            program = read_program(params.program_path)
        except ProgramError as e:
            raise ValueError(str(e)) from None
        problems = program_problems(program, limits)
        if problems:
            raise ValueError(f'{params.program_path}: {"; ".join(problems)}')
        self.frame = params.frame_id
        if program.frame_id and program.frame_id != self.frame:
            raise ValueError(
                f'{params.program_path}: its frame_id {program.frame_id!r} is not the '
                f'parameter frame_id {self.frame!r}'
            )
        self.exit_when_done = params.exit_when_done
        self.realtime = params.realtime
        self.done = threading.Event()
        self.exit_code = 0
        self.limiter = WarningLimiter(self.get_logger())
        self.live = LiveExecution(
            program, limits, params.input_timeout_s, self.limiter.warn, self.get_logger().info
        )
        self._encode = SensorEncoder(self.frame)
        self._listened = False  # a driver subscribes target_frame (once seen, for good)
        self._opening: float | None = None  # the last gripper_command sent
        self._status: tuple = ()
        self.published = 0
        self.pub_frame = self.create_publisher(PoseStamped, TARGET_FRAME, 10)
        self.pub_wrench = self.create_publisher(WrenchStamped, TARGET_WRENCH, 10)
        self.pub_gripper = self.create_publisher(Float64MultiArray, GRIPPER_COMMAND, 10)
        self.pub_status = self.create_publisher(String, EXECUTION_STATUS, STATUS_QOS)
        qos = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(String, ABORT, self._on_abort, 10)
        self.create_subscription(GripperState, GRIPPER, self._on_gripper, qos, raw=True)
        self.create_subscription(PoseStamped, POSE, self._on_pose, qos, raw=True)
        self.create_subscription(WrenchStamped, WRENCH, self._on_wrench, qos, raw=True)
        self.create_timer(params.input_timeout_s / 2, self._watchdog)
        self._publish_status()
        self.get_logger().info(
            f'program {params.program_path}: {len(program.steps)} steps; waiting for '
            f'{WRENCH}, {POSE} and a driver following {TARGET_FRAME}'
        )

    # ------------------------------------------------------------------ input
    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_pose(self, buf: bytes) -> None:
        got = self.limiter.decoded(decode_pose, buf, 'pose')
        if got is None:
            return
        _, p, q = got
        self._send(self.live.on_pose(self._now(), p, q))

    def _on_gripper(self, buf: bytes) -> None:
        got = self.limiter.decoded(decode_gripper, buf, 'gripper')
        if got is None:
            return
        _, width, _ = got
        self.live.on_gripper(width)

    def _on_wrench(self, buf: bytes) -> None:
        got = self.limiter.decoded(decode_wrench_frame, buf, 'wrench')
        if got is None:
            return
        ns, f, m, frame = got
        now = self._now()
        if frame and frame != self.frame:
            why = f'a wrench in frame {frame!r}, not {self.frame!r}'
            self._send(self.live.hold_for('frame', why))
            return
        if not self._listened:
            self._listened = self.count_subscribers(TARGET_FRAME) > 0
        self._send(self.live.on_wrench(now, ns, f, m, may_start=self._listened), ns)

    def _on_abort(self, msg: String) -> None:
        reason = msg.data.strip() or '(no reason given)'
        was = self.live.ended
        self._send(self.live.abort(reason))
        if not was:
            self.get_logger().warning(f'abort: {reason}; holding the pose with no wrench, stopped')
        else:
            self.get_logger().info(f'abort after the program ended: {reason}')

    def _watchdog(self) -> None:
        self._send(self.live.on_tick(self._now()))

    # ------------------------------------------------------------------ output
    def _send(self, cmd: Command | None, stamp_ns: int | None = None) -> None:
        """Publish `cmd` (stamped with its sample's stamp, else now) and the status."""
        if cmd is not None:
            ns = self._now() if stamp_ns is None else stamp_ns
            self.pub_frame.publish(self._encode.pose(ns, cmd.position, cmd.orientation))
            self.pub_wrench.publish(self._encode.wrench(ns, cmd.force, cmd.torque))
            self.published += 1
            if cmd.opening is not None and cmd.opening != self._opening:
                self._opening = cmd.opening
                self.pub_gripper.publish(Float64MultiArray(data=[float(cmd.opening)]))
        if self.live.ended and not self.done.is_set():
            self._end()  # the final status, with the results
        elif not self.done.is_set():
            self._publish_status()

    def _publish_status(self, **extra) -> None:
        key = self.live.status_key()
        if key == self._status and not extra:
            return
        self._status = key
        self.pub_status.publish(String(data=json.dumps({**self.live.status(), **extra})))

    def _end(self) -> None:
        live = self.live
        code = 0 if live.outcome == 'done' else 1
        results = [
            {'step': r.index + 1, 'kind': r.kind, 'outcome': r.outcome, 'reason': r.reason}
            for r in live.runner.results
        ]
        self._publish_status(results=results, lag=live.lag())
        self.done.set()
        if not self.exit_when_done:
            if code:
                self.get_logger().error(f'{live.outcome}: {live.reason}; commanding nothing more')
            return
        self.exit_code = code
        if code:
            # The one line of a failed run, as a start-up error's (nodes/runner.py).
            print(f'kroco-executor: {live.outcome}: {live.reason}', flush=True)

    def finished(self) -> bool:
        return self.exit_when_done and self.done.is_set()

    def close(self) -> None:
        lag = self.live.lag()
        behind = ''
        if lag:
            behind = (
                f"; commands made {lag['median_ms']:g} ms after their sample's stamp (median; "
                f'99 % within {lag["p99_ms"]:g}, all within {lag["min_ms"]:g} .. '
                f'{lag["max_ms"]:g} ms'
            )
            if 'max_behind_samples' in lag:
                behind += (
                    f'; behind the quickest: 99 % within {lag["p99_behind_samples"]:g} '
                    f'samples, all within {lag["max_behind_samples"]:g}'
                )
            behind += ')'
        outcome = self.live.outcome or f'not ended ({self.live.status()["state"]})'
        report_logger(self).info(
            f'{outcome}; stepped on {self.live.samples} samples, published {self.published} '
            f'commands, {self.limiter.total} warnings{behind}'
        )


def _spin(node: ExecutorNode) -> None:
    if node.realtime:
        # A control loop closed over the sensor stream: a core when a sample comes, also
        # on a loaded machine, as the simulated driver's thread has (nodes/driver.py).
        node.get_logger().info(f'control loop: {realtime_priority()}')
    spin_events(node, until=node.finished)
    if node.finished():
        # The last commands and the final status delivered before the process ends.
        for pub in node.publishers:
            pub.wait_for_all_acked(Duration(seconds=1.0))


def main(args=None) -> None:
    run_node('kroco-executor', ExecutorNode, args=args, spin=_spin)


if __name__ == '__main__':
    main()
