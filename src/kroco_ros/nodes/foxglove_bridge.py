"""kroco-foxglove: the graph live in Foxglove, and corrections back from it.

A Foxglove WebSocket server (foxglove-sdk) on `host`:`port` (127.0.0.1:8765 by default)
with one channel per contract topic a teacher watches, in schemas Foxglove decodes with no
plugin (nodes/foxglove_channels.py): `/wrench` (JSON, decimated to `decimate_hz`), `/pose`
(foxglove.PoseInFrame, decimated likewise, for the 3D panel), `/gripper`,
`/contact_windows` (a summary of each window, not its samples), `/skill_labels`,
`/skill_correction_receipts` and `/skill_instances`.

It never slows the graph: every subscription is best effort (a reliable publisher serves
a best-effort subscriber and never waits for it) with a queue of one for the sensor
topics, deeper for the rare labels and receipts; the 1 kHz wrench and pose are taken as
raw CDR and decoded only when a sample is due for the viewer, and the sensor topics are
subscribed at all only while a client subscribes to their channel. What a slow viewer cannot
take is dropped by the server (its per-client backlog), not by the graph.

Client publishing (the ClientPublish capability): a client that advertises a channel
named `/skill_corrections` (JSON) and sends `{"window_id", "skill", "teacher",
"withdraw"}` on it publishes a kroco_msgs SkillCorrection on `skill_corrections`; the
classifier's receipts come back on `/skill_correction_receipts`. With `token` set, every
such message must carry `"token": <the token>` or it is refused with a warning and
nothing is published. Served beyond loopback (`host` not 127.x, ::1 or localhost), the
token is required: the node refuses to start without one.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import foxglove
from foxglove.channels import PoseInFrameChannel
from foxglove.messages import Pose, PoseInFrame, Quaternion, Timestamp, Vector3
from foxglove.websocket import Capability, ChannelView, Client, ClientChannel, ServerListener
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from kroco_msgs.msg import (
    ContactWindow,
    GripperState,
    SkillCorrection,
    SkillCorrectionReceipt,
    SkillInstance,
    SkillLabel,
)
from kroco_ros.messages.convert import decode_gripper, decode_pose, decode_wrench_frame
from kroco_ros.messages.qos import ALL_KEPT
from kroco_ros.messages.topics import (
    CONTACT_WINDOWS,
    GRIPPER,
    POSE,
    SKILL_CORRECTION_RECEIPTS,
    SKILL_CORRECTIONS,
    SKILL_INSTANCES,
    SKILL_LABELS,
    WRENCH,
)
from kroco_ros.nodes import foxglove_channels as fc
from kroco_ros.nodes.loopback import is_loopback
from kroco_ros.nodes.runner import report_logger, run_node, spin_events
from kroco_ros.nodes.warn import WarningLimiter

#: The sensor topics: the latest sample only.
SENSOR_VIEW_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
)
#: Windows, labels, receipts, instances: a few a second at most, a burst kept for the view.
EVENT_VIEW_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT
)
#: The client channel whose messages become SkillCorrections.
CORRECTIONS_CHANNEL = '/' + SKILL_CORRECTIONS
#: How soon a sensor topic is subscribed once a client looks at its channel (and dropped
#: once none does).
SENSOR_CHECK_S = 0.2
#: The gripper's message rate is low (tens of Hz): shown at most this often.
GRIPPER_HZ = 20.0


class _Due:
    """At most `hz` a second, by the wall clock of arrival (0: every one)."""

    def __init__(self, hz: float):
        self.period = 1.0 / hz if hz > 0 else 0.0
        self.next = 0.0

    def __call__(self) -> bool:
        now = time.monotonic()
        if now < self.next:
            return False
        self.next = now + self.period
        return True


class FoxgloveBridge(Node):
    def __init__(self, **kwargs):
        super().__init__('kroco_foxglove', **kwargs)
        self.host = str(self._param('host', '127.0.0.1', 'address to serve on'))
        port = self._param('port', 8765, 'TCP port (0: any free one)')
        hz = self._param('decimate_hz', 50.0, 'wrench and pose samples shown per second')
        self.token = str(self._param('token', '', 'what client corrections must carry'))
        if not isinstance(port, int) or not 0 <= port <= 65535:
            raise ValueError(f'parameter port = {port!r}: must be 0 .. 65535')
        if not hz >= 0.0:
            raise ValueError(f'parameter decimate_hz = {hz!r}: must be >= 0 (0: every sample)')
        if not is_loopback(self.host) and not self.token:
            raise ValueError(
                f'parameter host = {self.host!r} serves beyond this machine: set the '
                'parameter token too, so that nobody else on the network can send corrections'
            )
        self.limiter = WarningLimiter(self.get_logger())
        self.counts = {'shown': 0, 'corrections': 0, 'refused': 0}
        self._lock = threading.Lock()
        self._client_topics: dict[tuple[int, int], str] = {}
        self.ctx = foxglove.Context()
        self.channels = {
            name: self._json_channel('/' + topic, schema)
            for name, topic, schema in (
                ('wrench', WRENCH, 'kroco.Wrench'),
                ('gripper', GRIPPER, 'kroco.Gripper'),
                ('windows', CONTACT_WINDOWS, 'kroco.ContactWindow'),
                ('labels', SKILL_LABELS, 'kroco.SkillLabel'),
                ('receipts', SKILL_CORRECTION_RECEIPTS, 'kroco.SkillCorrectionReceipt'),
                ('instances', SKILL_INSTANCES, 'kroco.SkillInstance'),
            )
        }
        self.pose_channel = PoseInFrameChannel('/' + POSE, context=self.ctx)
        self._wrench_due, self._pose_due, self._grip_due = _Due(hz), _Due(hz), _Due(GRIPPER_HZ)
        self.pub = self.create_publisher(SkillCorrection, SKILL_CORRECTIONS, ALL_KEPT)
        # The sensor topics are subscribed only while a client looks at their channel:
        # 1 kHz reaching a reader costs a tenth of a core even when nothing is decoded.
        self._sensors = (
            (WrenchStamped, WRENCH, self._on_wrench, self.channels['wrench']),
            (PoseStamped, POSE, self._on_pose, self.pose_channel),
            (GripperState, GRIPPER, self._on_gripper, self.channels['gripper']),
        )
        self.sensor_subs: dict[str, Any] = {}
        self.create_timer(SENSOR_CHECK_S, self._follow_viewers)
        for msg, topic, key, convert in (
            (ContactWindow, CONTACT_WINDOWS, 'windows', fc.window_json),
            (SkillLabel, SKILL_LABELS, 'labels', fc.label_json),
            (SkillCorrectionReceipt, SKILL_CORRECTION_RECEIPTS, 'receipts', fc.receipt_json),
            (SkillInstance, SKILL_INSTANCES, 'instances', fc.instance_json),
        ):
            self.create_subscription(msg, topic, self._viewer(key, convert), EVENT_VIEW_QOS)
        self.server = foxglove.start_server(
            name='kroco_ros',
            host=self.host,
            port=port,
            capabilities=[Capability.ClientPublish],
            supported_encodings=['json'],
            server_listener=_Listener(self),
            context=self.ctx,
        )
        self.port = int(self.server.port)
        self.get_logger().info(
            f'Foxglove WebSocket server on ws://{self.host}:{self.port} '
            f'(wrench and pose at {hz:g} Hz; corrections on {CORRECTIONS_CHANNEL}'
            f'{", with the token" if self.token else ""})'
        )

    def _viewer(self, key: str, convert: Callable[[Any], dict]) -> Callable[[Any], None]:
        channel = self.channels[key]

        def show(m) -> None:
            if channel.has_sinks():  # nobody looking: not even converted
                self._show(key, convert(m))

        return show

    def _param(self, name: str, default, what: str):
        return self.declare_parameter(
            name, default, ParameterDescriptor(description=what, read_only=True)
        ).value

    def _json_channel(self, topic: str, schema: str) -> foxglove.Channel:
        return foxglove.Channel(
            topic,
            message_encoding='json',
            schema=foxglove.Schema(
                name=schema, encoding='jsonschema', data=fc.schema_bytes(schema)
            ),
            context=self.ctx,
        )

    def _follow_viewers(self) -> None:
        for msg, topic, callback, channel in self._sensors:
            looked_at = channel.has_sinks()
            if looked_at and topic not in self.sensor_subs:
                self.sensor_subs[topic] = self.create_subscription(
                    msg, topic, callback, SENSOR_VIEW_QOS, raw=True
                )
            elif not looked_at and topic in self.sensor_subs:
                self.destroy_subscription(self.sensor_subs.pop(topic))

    # -- the graph -> the viewer ---------------------------------------------------------

    def _show(self, key: str, doc: dict) -> None:
        channel = self.channels[key]
        if channel.has_sinks():
            channel.log(doc)
            self.counts['shown'] += 1

    def _on_wrench(self, buf: bytes) -> None:
        if not self.channels['wrench'].has_sinks() or not self._wrench_due():
            return
        try:
            ns, force, torque, frame = decode_wrench_frame(buf)
        except (ValueError, IndexError) as e:
            self.limiter.warn('bad_wrench', f'a wrench message that does not decode: {e}')
            return
        self._show('wrench', fc.wrench_json(ns, force, torque, frame))

    def _on_pose(self, buf: bytes) -> None:
        if not self.pose_channel.has_sinks() or not self._pose_due():
            return
        try:
            ns, p, q = decode_pose(buf)
        except (ValueError, IndexError) as e:
            self.limiter.warn('bad_pose', f'a pose message that does not decode: {e}')
            return
        self.pose_channel.log(
            PoseInFrame(
                timestamp=Timestamp(ns // 10**9, ns % 10**9),
                frame_id='base',
                pose=Pose(
                    position=Vector3(x=p[0], y=p[1], z=p[2]),
                    orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
                ),
            )
        )
        self.counts['shown'] += 1

    def _on_gripper(self, buf: bytes) -> None:
        if not self.channels['gripper'].has_sinks() or not self._grip_due():
            return
        try:
            ns, width, status = decode_gripper(buf)
        except (ValueError, IndexError) as e:
            self.limiter.warn('bad_gripper', f'a gripper message that does not decode: {e}')
            return
        self._show('gripper', fc.gripper_json(ns, width, status))

    # -- the viewer -> the graph (foxglove.websocket.ServerListener, the server's threads)

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.get_logger().info(f'client {client.id} subscribed to {channel.topic}')

    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        with self._lock:
            self._client_topics[(client.id, channel.id)] = channel.topic
        if channel.topic.lstrip('/') != SKILL_CORRECTIONS:
            self.limiter.warn(
                'client_topic',
                f'client {client.id} advertised {channel.topic!r}: only '
                f'{CORRECTIONS_CHANNEL} is taken, its messages are ignored',
            )

    def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
        with self._lock:
            self._client_topics.pop((client.id, client_channel_id), None)

    def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
        with self._lock:
            topic = self._client_topics.get((client.id, client_channel_id), '')
        if topic.lstrip('/') != SKILL_CORRECTIONS:
            return
        try:
            window_id, skill, teacher, withdraw = fc.parse_correction(data, self.token)
        except fc.CorrectionError as e:
            self.counts['refused'] += 1
            self.limiter.warn('bad_correction', f'client {client.id}: correction refused: {e}')
            return
        msg = SkillCorrection(window_id=window_id, skill=skill, teacher=teacher)
        msg.withdraw = withdraw
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)
        self.counts['corrections'] += 1
        what = 'withdrawal' if withdraw else repr(skill)
        self.get_logger().info(f'client {client.id}: correction of window {window_id}: {what}')

    def close(self) -> None:
        self.server.stop()
        report_logger(self).info(
            f'showed {self.counts["shown"]} messages; published {self.counts["corrections"]} '
            f'corrections from clients, refused {self.counts["refused"]}'
        )


class _Listener(ServerListener):
    """The server's callbacks (on its own threads), passed on to the bridge."""

    def __init__(self, bridge: FoxgloveBridge):
        self.bridge = bridge

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.bridge.on_subscribe(client, channel)

    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        self.bridge.on_client_advertise(client, channel)

    def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
        self.bridge.on_client_unadvertise(client, client_channel_id)

    def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
        self.bridge.on_message_data(client, client_channel_id, data)


def main(args=None) -> None:
    run_node('kroco-foxglove', FoxgloveBridge, args=args, spin=spin_events)


if __name__ == '__main__':
    main()
