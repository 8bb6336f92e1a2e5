"""The driver's command topics (docs/contract.md "Commanding the arm"), for both scenes.

`CommandTopics` subscribes `target_frame`, `target_wrench`, `gripper_command` and `abort`
(the ones asked for) on a driver node and hands each message over to a
`CommandMailbox` (core/commanding.py), which the simulation thread reads once per physics
step. The callbacks run on the node's executor: they only convert, check the frame and
offer; what is refused or limited is logged through the driver's WarningLimiter (one line
per kind every 2 s at most), and every abort's reason is logged as a warning, each one.
"""

from __future__ import annotations

from collections.abc import Callable

from geometry_msgs.msg import PoseStamped, WrenchStamped
from std_msgs.msg import Float64MultiArray, String

from kroco_ros.core.commanding import CommandMailbox
from kroco_ros.messages.convert import time_to_ns
from kroco_ros.messages.topics import ABORT, GRIPPER_COMMAND, TARGET_FRAME, TARGET_WRENCH
from kroco_ros.nodes.warn import WarningLimiter

ALL = (TARGET_FRAME, TARGET_WRENCH, GRIPPER_COMMAND, ABORT)


class CommandTopics:
    """The subscriptions of `topics` on `node`, offering into `mailbox`. `frame_id`: the
    driver's base frame (an empty frame_id is taken as it). `on_abort(reason)` runs after
    the mailbox took an abort; `gripper_refusal` is a reason to refuse every gripper
    command (a tool fixed in the hand), None to take them."""

    def __init__(
        self,
        node,
        mailbox: CommandMailbox,
        frame_id: str,
        limiter: WarningLimiter,
        topics=ALL,
        on_abort: Callable[[str], None] | None = None,
        gripper_refusal: str | None = None,
    ):
        self.node, self.mailbox, self.frame_id, self.limiter = node, mailbox, frame_id, limiter
        self.on_abort = on_abort
        self.gripper_refusal = gripper_refusal
        self.received = 0
        handlers = {
            TARGET_FRAME: (PoseStamped, self._on_target),
            TARGET_WRENCH: (WrenchStamped, self._on_wrench),
            GRIPPER_COMMAND: (Float64MultiArray, self._on_gripper),
            ABORT: (String, self._on_abort),
        }
        for topic in topics:
            typ, callback = handlers[topic]
            node.create_subscription(typ, topic, callback, 10)

    def _frame_ok(self, topic: str, frame: str) -> bool:
        if frame in ('', self.frame_id):
            return True
        self.limiter.warn(
            f'{topic}_frame',
            f'{topic} in frame {frame!r}, not the base frame {self.frame_id!r}: refused; '
            'the last one holds',
        )
        self.mailbox.refused += 1
        return False

    def _result(self, topic: str, why: str | None) -> None:
        self.received += 1
        if why is not None:
            self.limiter.warn(topic, f'{topic}: {why}')

    def _on_target(self, msg: PoseStamped) -> None:
        if not self._frame_ok(TARGET_FRAME, msg.header.frame_id):
            return
        p, o = msg.pose.position, msg.pose.orientation
        why = self.mailbox.offer_target(
            (p.x, p.y, p.z), (o.x, o.y, o.z, o.w), time_to_ns(msg.header.stamp)
        )
        self._result(TARGET_FRAME, why)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        if not self._frame_ok(TARGET_WRENCH, msg.header.frame_id):
            return
        f, m = msg.wrench.force, msg.wrench.torque
        why = self.mailbox.offer_wrench(
            (f.x, f.y, f.z), (m.x, m.y, m.z), time_to_ns(msg.header.stamp)
        )
        self._result(TARGET_WRENCH, why)

    def _on_gripper(self, msg: Float64MultiArray) -> None:
        if self.gripper_refusal is not None:
            why: str | None = self.gripper_refusal
        elif len(msg.data) != 1:
            why = f'needs one value (0 open .. 1 closed), got {len(msg.data)}: refused'
        else:
            why = self.mailbox.offer_opening(msg.data[0])
        self._result(GRIPPER_COMMAND, why)

    def _on_abort(self, msg: String) -> None:
        self.mailbox.abort(self.node.get_clock().now().nanoseconds)
        reason = msg.data.strip() or '(no reason given)'
        hold = self.mailbox.limits.abort_hold_s
        self.node.get_logger().warning(  # each one: an abort is never held back
            f'abort: {reason}; holding, commands ignored for {hold:g} s'
        )
        if self.on_abort is not None:
            self.on_abort(reason)
