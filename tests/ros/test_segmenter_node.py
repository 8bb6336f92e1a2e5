"""The segmenter node in-process: windows from a synthetic stream, and bad input survived."""

import math

import numpy as np
import pytest

pytest.importorskip('rclpy')

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor

from kroco_msgs.msg import ContactWindow, GripperState
from kroco_ros.messages.convert import msg_to_window, ns_to_time
from kroco_ros.nodes.segmenter import Segmenter
from support.rosutil import spin_until, wait_for_subscribers

T0 = 1_765_000_000 * 10**9
RATE = 200.0


class Feeder:
    def __init__(self, ctx):
        import rclpy

        self.node = rclpy.create_node('feeder', context=ctx)
        self.wrench = self.node.create_publisher(WrenchStamped, 'wrench', 1000)
        self.pose = self.node.create_publisher(PoseStamped, 'pose', 1000)
        self.gripper = self.node.create_publisher(GripperState, 'gripper', 1000)
        self.windows = []  # closed windows
        self.updates = []  # open windows' updates
        self.node.create_subscription(ContactWindow, 'contact_windows', self._on_window, 100)

    def _on_window(self, m) -> None:
        (self.updates if m.open else self.windows).append(m)

    def sample(self, ns, fz, parts=('wrench', 'pose', 'gripper'), x=0.0):
        stamp = ns_to_time(ns)
        if 'wrench' in parts:
            w = WrenchStamped()
            w.header.stamp = stamp
            w.wrench.force.z = fz
            self.wrench.publish(w)
        if 'pose' in parts:
            p = PoseStamped()
            p.header.stamp = stamp
            p.pose.position.x = x
            p.pose.orientation.w = 1.0
            self.pose.publish(p)
        if 'gripper' in parts:
            g = GripperState()
            g.header.stamp = stamp
            g.grasp_status = GripperState.NO_OBJECT
            self.gripper.publish(g)


@pytest.fixture
def graph(ros_context):
    seg = Segmenter(context=ros_context)
    feeder = Feeder(ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(seg)
    ex.add_node(feeder.node)
    assert wait_for_subscribers(ex, [feeder.wrench, feeder.pose, feeder.gripper])
    assert spin_until(ex, lambda: feeder.node.count_publishers('contact_windows') > 0)
    yield seg, feeder, ex
    ex.shutdown()
    seg.destroy_node()
    feeder.node.destroy_node()


def _stream(feeder, ex, profile, start_ns=T0):
    """Publish fz = profile(t) at RATE, spinning as we go."""
    for k, fz in enumerate(profile):
        feeder.sample(start_ns + int(k * 1e9 / RATE), fz, x=k * 1e-3)
        if k % 20 == 0:
            ex.spin_once(timeout_sec=0)


def test_two_contacts_give_two_windows(graph):
    seg, feeder, ex = graph
    t = np.arange(0, 3.0, 1 / RATE)
    fz = np.where((t > 0.5) & (t < 1.0), 6.0, 0.0) + np.where((t > 1.1) & (t < 1.4), 6.0, 0.0)
    fz += np.where((t > 2.0) & (t < 2.5), 6.0, 0.0)
    _stream(feeder, ex, fz)
    # Every sample segmented (the join holds the newest until a later message) and every
    # window published received: no third one can come.
    assert spin_until(
        ex, lambda: seg.stream.samples == len(t) - 1 and len(feeder.windows) == seg.windows, 10.0
    )
    assert len(feeder.windows) == 2, 'the 100 ms gap is merged, the 600 ms gap is not'
    w0, w1 = (msg_to_window(m) for m in feeder.windows)
    assert abs(w0.t[0] - (T0 * 1e-9 + 0.505)) < 1e-6 and abs(w0.t[-1] - (T0 * 1e-9 + 1.395)) < 1e-6
    assert abs(w1.duration - 0.49) < 1e-6
    assert feeder.windows[1].id == feeder.windows[0].id + 1
    assert feeder.windows[0].header.frame_id == 'base'
    assert len(w0) == len(w0.t) and np.all(np.diff(w0.t) > 0)
    # While each contact was open (open_update_s 0.25 s): updates under the id its closed
    # window carries, each the samples since the last, their times counted from its start.
    first = [m for m in feeder.updates if m.id == feeder.windows[0].id]
    assert len(first) >= 2 and {m.id for m in feeder.updates} <= {m.id for m in feeder.windows}
    assert [m.first_sample for m in first] == list(np.cumsum([0] + [len(m.t) for m in first[:-1]]))
    assert all(m.start == feeder.windows[0].start for m in first)
    parts = np.concatenate([np.frombuffer(m.t) for m in first])
    assert np.array_equal(parts, np.frombuffer(feeder.windows[0].t)[: len(parts)])
    assert seg.open_updates == len(feeder.updates)


def test_bad_samples_are_dropped_and_the_node_keeps_working(graph):
    seg, feeder, ex = graph
    warnings = []
    seg.limiter.logger = type('L', (), {'warning': lambda self, t: warnings.append(t)})()
    seg.limiter.period_s = 0.0
    ns = [T0 + int(k * 1e9 / RATE) for k in range(400)]
    for k in range(400):
        fz = 6.0 if 100 <= k < 200 else 0.0
        if k == 120:
            feeder.sample(ns[k], math.nan)  # NaN force
            feeder.sample(ns[k], 6.0, parts=('pose', 'gripper'))
            continue
        if k == 130:
            feeder.sample(ns[k], float('inf'), parts=('wrench',))  # infinite, then a good one
        feeder.sample(ns[k], fz)
        if k == 150:
            feeder.sample(ns[k - 10], fz)  # out of order
            feeder.sample(ns[k], fz)  # duplicate stamp
        if k % 20 == 0:
            ex.spin_once(timeout_sec=0)
    assert spin_until(ex, lambda: len(feeder.windows) >= 1, 10.0)
    w = msg_to_window(feeder.windows[0])
    assert np.isfinite(w.force).all()
    assert abs(w.duration - 99 / RATE) < 1e-6 and len(w) == 99, 'only the NaN sample is missing'
    text = '\n'.join(warnings)
    assert 'NaN or infinite' in text and 'older than' in text
    assert ('repeats' in text) or ('second wrench' in text)
    # ... and it still segments what comes next.
    _stream(
        feeder, ex, np.r_[np.zeros(10), np.full(40, 5.0), np.zeros(80)], start_ns=ns[-1] + 10**7
    )
    assert spin_until(ex, lambda: len(feeder.windows) >= 2, 10.0)


def test_a_gripper_that_never_publishes_and_a_frame_that_changes_warn_once_each(graph):
    # Bad input to the join (issue 13 item 7), through the node's rate-limited log.
    seg, feeder, ex = graph
    warnings = []
    seg.limiter.logger = type('L', (), {'warning': lambda self, t: warnings.append(t)})()
    for k in range(900):
        ns = T0 + int(k * 1e9 / RATE)
        w = WrenchStamped()
        w.header.stamp = ns_to_time(ns)
        w.header.frame_id = 'base' if k < 450 else 'tool0'
        w.wrench.force.z = 6.0 if (k // 150) % 2 else 0.0
        feeder.wrench.publish(w)
        feeder.sample(ns, 0.0, parts=('pose',))  # no gripper at all
        if k % 20 == 0:
            ex.spin_once(timeout_sec=0)
    assert spin_until(ex, lambda: len(feeder.windows) >= 2, 10.0)
    for m in feeder.windows:
        assert set(m.grasp_status) == {-2} and all(math.isnan(x) for x in m.gripper_width)
    assert sum('no gripper state' in t for t in warnings) == 1
    assert sum("frame_id changed from 'base' to 'tool0'" in t for t in warnings) == 1


def test_the_node_declares_its_parameter_tables(ros_context):
    """Names, values and types: the node declares messages/sensors.py PARAMETERS and
    core/conditioning.py PARAMETERS, no other (tests/core/test_defaults.py ties those
    to the core dataclasses' defaults)."""
    import rclpy
    from rclpy.parameter import Parameter

    from kroco_ros.core.conditioning import PARAMETERS as CONDITIONING
    from kroco_ros.messages.sensors import PARAMETERS

    plain = rclpy.create_node('plain', context=ros_context)  # what every node declares
    seg = Segmenter(context=ros_context)
    try:
        names = set(seg.list_parameters([], 0).names) - set(plain.list_parameters([], 0).names)
        declared = {p.name: p for p in seg.get_parameters(sorted(names))}
    finally:
        seg.destroy_node()
        plain.destroy_node()
    table = {**PARAMETERS, **CONDITIONING}
    assert names == set(table)
    for name, value in table.items():
        p = declared[name]
        assert p.type_ == Parameter.Type.from_parameter_value(value), name
        assert (list(p.value) if isinstance(value, list) else p.value) == value, name
