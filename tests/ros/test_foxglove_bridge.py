"""kroco-foxglove spoken to by a Foxglove WebSocket client (`foxglove.websocket.v1`, the
`websockets` library): serverInfo and advertise, a subscription that delivers the
classifier's label as JSON, a correction published by the client that reaches the
classifier as a SkillCorrection and whose receipt comes back; the token rule."""

from __future__ import annotations

import contextlib
import json
import struct
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('foxglove')
from rclpy.parameter import Parameter
from websockets.sync.client import connect

from kroco_msgs.msg import SkillCorrection
from kroco_ros.messages.convert import window_to_msg
from kroco_ros.messages.qos import ALL_KEPT
from kroco_ros.nodes.foxglove_bridge import FoxgloveBridge
from support.classifier_graph import classifier_graph, save_press_slide_model
from support.rosutil import spin_until
from support.windows import T0, synthetic_window

#: foxglove-sdk 0.30's server speaks the protocol under its new name (`foxglove.sdk.v1`,
#: the messages of `foxglove.websocket.v1`); the Foxglove app offers both.
SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']


@pytest.fixture(scope='module')
def model_file(tmp_path_factory):
    return save_press_slide_model(tmp_path_factory.mktemp('model') / 'model.npz')


def _bridge(ctx, **params) -> FoxgloveBridge:
    params.setdefault('port', 0)  # any free port, on 127.0.0.1 (the default host)
    return FoxgloveBridge(
        context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
    )


class Client:
    """A Foxglove protocol client, read while the executor spins (one thread)."""

    def __init__(self, port: int, ex):
        self._stack = contextlib.ExitStack()
        url = f'ws://127.0.0.1:{port}'
        self.ws = self._stack.enter_context(connect(url, subprotocols=SUBPROTOCOLS, open_timeout=5))
        assert self.ws.subprotocol in SUBPROTOCOLS
        self.ex = ex
        self.json: list[dict] = []  # the server's text messages, in order
        self.data: list[tuple[int, dict]] = []  # (subscription id, message) of binary ones

    def pump(self, cond, timeout_s: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout_s
        while not cond():
            if time.monotonic() > deadline:
                return False
            self.ex.spin_once(timeout_sec=0.005)
            try:
                frame = self.ws.recv(timeout=0.005)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                self.json.append(json.loads(frame))
            elif frame[0] == 0x01:  # message data: op, subscription id, log time, payload
                (sub,) = struct.unpack_from('<I', frame, 1)
                self.data.append((sub, json.loads(frame[13:])))
        return True

    def op(self, name: str) -> list[dict]:
        return [m for m in self.json if m.get('op') == name]

    def channels(self) -> dict[str, dict]:
        return {c['topic']: c for m in self.op('advertise') for c in m['channels']}

    def send(self, doc: dict) -> None:
        self.ws.send(json.dumps(doc))

    def publish(self, channel_id: int, doc: dict) -> None:
        self.ws.send(b'\x01' + struct.pack('<I', channel_id) + json.dumps(doc).encode())

    def subscribe(self, **ids: int) -> None:
        """Subscribe with id N to the channel of each `topic=N` (a topic without its slash)."""
        channels = self.channels()
        subs = [{'id': n, 'channelId': channels['/' + t]['id']} for t, n in ids.items()]
        self.send({'op': 'subscribe', 'subscriptions': subs})

    def advertise(self, channel_id: int, topic: str, schema_name: str = '') -> None:
        channel = {'id': channel_id, 'topic': topic, 'encoding': 'json', 'schemaName': schema_name}
        self.send({'op': 'advertise', 'channels': [channel]})

    def close(self) -> None:
        self._stack.close()


def test_a_client_sees_labels_and_its_correction_is_receipted(ros_context, model_file, tmp_path):
    with classifier_graph(ros_context, model_file, tmp_path / 'corrections.sqlite') as g:
        _node, peer, pub, _corr, labels, _warnings, ex = g
        corrections: list[SkillCorrection] = []
        peer.create_subscription(SkillCorrection, 'skill_corrections', corrections.append, ALL_KEPT)
        bridge = _bridge(ros_context)
        ex.add_node(bridge)
        client = Client(bridge.port, ex)
        try:
            assert client.pump(lambda: client.op('serverInfo') and len(client.channels()) >= 7)
            info = client.op('serverInfo')[0]
            assert 'clientPublish' in info['capabilities']
            channels = client.channels()
            assert {
                '/wrench',
                '/pose',
                '/gripper',
                '/contact_windows',
                '/skill_labels',
                '/skill_correction_receipts',
                '/skill_instances',
            } <= set(channels)
            label_ch = channels['/skill_labels']
            assert (label_ch['encoding'], label_ch['schemaEncoding']) == ('json', 'jsonschema')
            assert label_ch['schemaName'] == 'kroco.SkillLabel'
            assert 'unfamiliar' in json.loads(label_ch['schema'])['properties']
            assert channels['/pose']['schemaName'] == 'foxglove.PoseInFrame'
            client.subscribe(skill_labels=1, skill_correction_receipts=2)
            assert spin_until(ex, lambda: bridge.channels['labels'].has_sinks(), 5.0)
            assert spin_until(ex, lambda: peer.count_subscribers('skill_labels') >= 2, 5.0)

            rng = np.random.default_rng(3)
            pub.publish(window_to_msg(synthetic_window('press', rng, t0=T0), 41, 'base'))
            assert client.pump(lambda: labels and any(s == 1 for s, _ in client.data))
            shown = next(m for s, m in client.data if s == 1)
            told = labels[0]
            assert shown['window_id'] == 41 == told.window_id
            assert shown['skill'] == told.skill == 'press'
            assert shown['confidence'] == pytest.approx(told.confidence, abs=1e-6)
            assert shown['unfamiliar'] is bool(told.unfamiliar)
            assert shown['provisional'] is False and shown['progress'] == pytest.approx(1.0)
            assert shown['model_version'] == told.model_version
            assert set(shown['probabilities']) == {'press', 'press_and_slide'}
            assert shown['timestamp']['sec'] == told.header.stamp.sec

            client.advertise(7, '/skill_corrections', 'kroco.SkillCorrection')
            assert spin_until(ex, lambda: bridge._client_topics, 5.0)
            client.publish(7, {'window_id': 41, 'skill': 'press_and_slide', 'teacher': 'ada'})
            assert spin_until(ex, lambda: corrections, 5.0)
            c = corrections[0]
            assert (c.window_id, c.skill, c.teacher) == (41, 'press_and_slide', 'ada')
            assert c.withdraw is False
            assert client.pump(lambda: any(s == 2 for s, _ in client.data))
            receipt = next(m for s, m in client.data if s == 2)
            assert receipt['window_id'] == 41 and receipt['skill'] == 'press_and_slide'
            assert receipt['teacher'] == 'ada'
            assert receipt['stored'] is True and receipt['status'] in ('stored', 'in_model')
        finally:
            client.close()
            bridge.close()
            ex.remove_node(bridge)
            bridge.destroy_node()


def test_beyond_loopback_the_bridge_needs_a_token(ros_context):
    with pytest.raises(ValueError, match='token'):
        _bridge(ros_context, host='0.0.0.0')


def test_with_a_token_a_correction_without_it_is_refused(ros_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    peer = rclpy.create_node('peer', context=ros_context)
    corrections: list[SkillCorrection] = []
    peer.create_subscription(SkillCorrection, 'skill_corrections', corrections.append, ALL_KEPT)
    bridge = _bridge(ros_context, token='s3cret')
    warnings: list[str] = []
    bridge.limiter.period_s = 0.0
    bridge.limiter.logger = type('L', (), {'warning': lambda self, t: warnings.append(t)})()
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(bridge)
    ex.add_node(peer)
    client = Client(bridge.port, ex)
    try:
        assert spin_until(ex, lambda: bridge.pub.get_subscription_count() > 0, 5.0)
        client.advertise(3, '/skill_corrections')
        assert spin_until(ex, lambda: bridge._client_topics, 5.0)
        client.publish(3, {'window_id': 5, 'skill': 'press'})
        client.publish(3, {'window_id': 6, 'skill': 'press', 'token': 'wrong'})
        assert spin_until(ex, lambda: len(warnings) >= 2, 5.0)
        assert all('token' in w for w in warnings)
        client.publish(3, {'window_id': 7, 'skill': 'turn', 'token': 's3cret'})
        assert spin_until(ex, lambda: corrections, 5.0)
        spin_until(ex, lambda: False, 0.3)  # anything else on its way arrives meanwhile
        assert [(c.window_id, c.skill) for c in corrections] == [(7, 'turn')]
        assert bridge.counts['refused'] == 2 and bridge.counts['corrections'] == 1
    finally:
        client.close()
        bridge.close()
        ex.shutdown()
        bridge.destroy_node()
        peer.destroy_node()


def test_the_sensor_topics_are_subscribed_only_while_a_client_looks(ros_context):
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor

    peer = rclpy.create_node('driver_like', context=ros_context)
    pub = peer.create_publisher(WrenchStamped, 'wrench', 1000)  # reliable, as the driver's
    bridge = _bridge(ros_context, decimate_hz=0.0)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(bridge)
    ex.add_node(peer)
    client = Client(bridge.port, ex)
    try:
        assert client.pump(lambda: '/wrench' in client.channels())
        spin_until(ex, lambda: False, 0.5)
        assert pub.get_subscription_count() == 0 and not bridge.sensor_subs
        client.subscribe(wrench=9)
        assert spin_until(ex, lambda: pub.get_subscription_count() == 1, 5.0)
        w = WrenchStamped()
        w.header.frame_id, w.header.stamp.sec = 'base', 12
        w.wrench.force.z, w.wrench.torque.x = 4.5, -0.25
        assert client.pump(lambda: pub.publish(w) or any(s == 9 for s, _ in client.data), 5.0)
        shown = next(m for s, m in client.data if s == 9)
        assert shown['force'] == {'x': 0.0, 'y': 0.0, 'z': 4.5}
        assert shown['torque']['x'] == -0.25 and shown['frame_id'] == 'base'
        assert shown['timestamp'] == {'sec': 12, 'nsec': 0}
        client.send({'op': 'unsubscribe', 'subscriptionIds': [9]})
        assert spin_until(ex, lambda: pub.get_subscription_count() == 0, 5.0)
    finally:
        client.close()
        bridge.close()
        ex.shutdown()
        bridge.destroy_node()
        peer.destroy_node()
