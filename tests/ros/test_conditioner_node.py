"""kroco-conditioner publishes one conditioned_wrench per wrench sample with its stamp:
unchanged with no parameters, by the segmenter's conditioning parameters the same numbers
as core/conditioning offline, and past bad input with a warning."""

import numpy as np
import pytest

pytest.importorskip('rclpy')

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from kroco_ros.core.conditioning import Conditioner, Payload, conditioning_params
from kroco_ros.messages.convert import ns_to_time, time_to_ns
from kroco_ros.nodes.conditioner import ConditionerNode
from support.rosutil import spin_until, wait_for_subscribers

T0 = 1_765_000_000 * 10**9
RATE = 500.0
PAYLOAD = Payload(1.2, (0.0, 0.02, 0.08), (0.3, -0.2, 0.5), (0.02, 0.01, -0.01))


class Rig:
    """The conditioner, a feeder publishing wrench and pose, and a listener, in lockstep."""

    def __init__(self, ctx, **params):
        import rclpy

        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.node = ConditionerNode(context=ctx, parameter_overrides=overrides)
        self.peer = rclpy.create_node('feeder', context=ctx)
        self.got: list[WrenchStamped] = []
        self.peer.create_subscription(WrenchStamped, 'conditioned_wrench', self.got.append, 1000)
        self.pub_w = self.peer.create_publisher(WrenchStamped, 'wrench', 1000)
        self.pub_p = self.peer.create_publisher(PoseStamped, 'pose', 1000)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.ex.add_node(self.peer)
        pubs = [self.pub_w] + ([self.pub_p] if self.node.needs_pose else [])
        assert wait_for_subscribers(self.ex, pubs)
        assert spin_until(self.ex, lambda: self.peer.count_subscribers('conditioned_wrench') > 0)
        assert spin_until(self.ex, lambda: self.pub_w.get_subscription_count() > 0)

    def send(self, ns, wrench, q=(0.0, 0.0, 0.0, 1.0), frame='base', position=(0.4, 0.0, 0.3)):
        p = PoseStamped()
        p.header.stamp, p.header.frame_id = ns_to_time(ns), 'base'
        p.pose.position.x, p.pose.position.y, p.pose.position.z = map(float, position)
        o = p.pose.orientation
        o.x, o.y, o.z, o.w = map(float, q)
        w = WrenchStamped()
        w.header.stamp, w.header.frame_id = ns_to_time(ns), frame
        w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = map(float, wrench[:3])
        w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = map(float, wrench[3:])
        if self.node.needs_pose:
            self.pub_p.publish(p)
            n = self.node.poses.latest
            spin_until(self.ex, lambda: self.node.poses.latest is not n, 2.0)
        k = self.node.received
        self.pub_w.publish(w)
        assert spin_until(self.ex, lambda: self.node.received > k, 2.0)

    def settle(self):
        """Everything published received."""
        assert spin_until(self.ex, lambda: len(self.got) == self.node.published, 5.0)

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        self.peer.destroy_node()


def _values(m: WrenchStamped) -> np.ndarray:
    f, t = m.wrench.force, m.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def _turning(n):
    """A tool tilting by 60 degrees about x, carrying PAYLOAD, with one press of 5 N."""
    t = np.arange(n) / RATE
    angle = 1.0 * t / t[-1]
    q = np.stack([np.sin(angle / 2), 0 * t, 0 * t, np.cos(angle / 2)], axis=1)
    f, m = PAYLOAD.wrench(q)
    f[(t > 0.1) & (t < 0.2), 2] += 5.0
    noise = np.random.default_rng(1).normal(0, 0.05, (n, 6))
    return T0 + (t * 1e9).astype(np.int64), np.hstack([f, m]) + noise, q


def test_with_no_parameters_every_wrench_is_passed_on_unchanged_with_its_stamp(ros_context):
    rig = Rig(ros_context)
    try:
        assert not rig.node.needs_pose  # nothing to compensate: no pose needed
        stamps, wrenches, _ = _turning(50)
        for ns, w in zip(stamps, wrenches):
            rig.send(int(ns), w)
        rig.settle()
        assert [time_to_ns(m.header.stamp) for m in rig.got] == stamps.tolist()
        assert all(m.header.frame_id == 'base' for m in rig.got)
        assert np.array_equal(np.array([_values(m) for m in rig.got]), wrenches)
    finally:
        rig.close()


def test_the_segmenters_conditioning_live_equals_core_conditioning_offline(ros_context, tmp_path):
    path = tmp_path / 'payload.yaml'
    PAYLOAD.save(path)
    params = {
        'compensate_payload': True,
        'payload_file': str(path),
        'filter_cutoff_hz': 20.0,
        'filter_rate_hz': RATE,
    }
    rig = Rig(ros_context, **params)
    try:
        stamps, wrenches, q = _turning(300)
        for ns, w, qk in zip(stamps, wrenches, q):
            rig.send(int(ns), w, qk)
        rig.settle()
        assert [time_to_ns(m.header.stamp) for m in rig.got] == stamps.tolist()
        live = np.array([_values(m) for m in rig.got])
        f, m = Conditioner(conditioning_params(**params)).condition(
            stamps, wrenches[:, :3], wrenches[:, 3:], q
        )
        offline = np.hstack([f, m])
        assert np.max(np.abs(live - offline)) < 1e-9
        # It did condition: the payload's 11.8 N weight is gone, the 5 N press remains.
        assert np.abs(wrenches[:20, 2]).min() > 10 and np.abs(live[:20, 2]).max() < 0.5
        assert live[:, 2].max() > 3.0
    finally:
        rig.close()


def test_bad_input_is_warned_about_and_the_conditioner_carries_on(ros_context, tmp_path):
    path = tmp_path / 'payload.yaml'
    PAYLOAD.save(path)
    params = {'compensate_payload': True, 'payload_file': str(path)}
    params |= {'filter_cutoff_hz': 20.0, 'filter_rate_hz': RATE}
    rig = Rig(ros_context, **params)
    warned = []
    rig.node.limiter.logger = type('L', (), {'warning': staticmethod(warned.append)})()
    try:
        stamps, wrenches, q = _turning(40)
        good = []
        for k, (ns, w, qk) in enumerate(zip(stamps, wrenches, q)):
            if k == 10:
                rig.send(int(ns), [np.nan, 0, 0, 0, 0, 0], qk)
            elif k == 20:
                rig.send(int(ns), w, qk, frame='tool0')
            elif k == 30:  # 50 ms back: a restarted driver's clock
                rig.send(int(ns) - 50_000_000, w, qk)
                good.append(int(ns) - 50_000_000)
            else:
                rig.send(int(ns), w, qk)
                good.append(int(ns))
        rig.settle()
        assert [time_to_ns(m.header.stamp) for m in rig.got] == good
        live = np.array([_values(m) for m in rig.got])
        assert np.all(np.isfinite(live))
        assert rig.node.skipped == 2 and rig.node.restarts == 1
        text = ' | '.join(warned)
        assert 'not finite' in text and "'tool0'" in text and 'earlier' in text, text
        # After the restart it goes on conditioning: the weight stays compensated.
        assert np.abs(live[-5:, 2]).max() < 0.5
    finally:
        rig.close()


def test_a_policy_model_and_the_conditioning_parameters_together_are_refused(ros_context, tmp_path):
    with pytest.raises(ValueError, match='leave the filter'):
        ConditionerNode(
            context=ros_context,
            parameter_overrides=[
                Parameter('policy_model_path', value=str(tmp_path / 'p.npz')),
                Parameter('filter_cutoff_hz', value=5.0),
                Parameter('filter_rate_hz', value=100.0),
            ],
        )
    with pytest.raises(ValueError, match='no such file'):
        ConditionerNode(
            context=ros_context,
            parameter_overrides=[Parameter('policy_model_path', value=str(tmp_path / 'p.npz'))],
        )
