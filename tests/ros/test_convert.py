"""The segmenter's fast CDR reading agrees with rclpy's own deserialiser."""

import numpy as np
import pytest

pytest.importorskip('rclpy')

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message

from kroco_msgs.msg import ContactWindow, GripperState
from kroco_ros.core.samples import Samples
from kroco_ros.messages.convert import (
    WindowFormatError,
    decode_gripper,
    decode_pose,
    decode_wrench,
    msg_to_window,
    window_to_msg,
)


@pytest.mark.parametrize('frame_id', ['', 'b', 'base', 'base_link', 'a' * 17])
def test_fast_decoders_match_rclpy(frame_id):
    rng = np.random.default_rng(len(frame_id))
    w = WrenchStamped()
    w.header.frame_id = frame_id
    w.header.stamp.sec, w.header.stamp.nanosec = 1_765_000_000, 123_456_789
    v = rng.normal(size=6)
    (
        w.wrench.force.x,
        w.wrench.force.y,
        w.wrench.force.z,
        w.wrench.torque.x,
        w.wrench.torque.y,
        w.wrench.torque.z,
    ) = map(float, v)
    ns, f, m = decode_wrench(serialize_message(w))
    assert ns == 1_765_000_000_123_456_789
    assert np.allclose(f + m, v, rtol=0, atol=0)

    p = PoseStamped()
    p.header = w.header
    q = rng.normal(size=7)
    (
        p.pose.position.x,
        p.pose.position.y,
        p.pose.position.z,
        p.pose.orientation.x,
        p.pose.orientation.y,
        p.pose.orientation.z,
        p.pose.orientation.w,
    ) = map(float, q)
    ns, pos, ori = decode_pose(serialize_message(p))
    assert ns == 1_765_000_000_123_456_789 and np.array_equal(pos + ori, q)

    g = GripperState()
    g.header = w.header
    g.width, g.grasp_status = 0.25, GripperState.HOLDING
    ns, width, status = decode_gripper(serialize_message(g))
    assert (ns, width, status) == (1_765_000_000_123_456_789, 0.25, 1)


def _window(n=20, t0=1_765_000_000.5):
    rng = np.random.default_rng(n)
    q = rng.normal(size=(n, 4))
    return Samples(
        t0 + np.arange(n) * 0.004,
        rng.normal(size=(n, 3)),
        q / np.linalg.norm(q, axis=1, keepdims=True),
        rng.normal(size=(n, 3)),
        rng.normal(size=(n, 3)),
        rng.random(n),
        rng.integers(-1, 2, n).astype(np.int8),
    )


def test_window_round_trip_through_cdr():
    w = _window()
    m = window_to_msg(w, 42, 'base')
    back = msg_to_window(deserialize_message(serialize_message(m), ContactWindow))
    assert m.id == 42 and m.header.frame_id == 'base'
    assert np.abs(back.t - w.t).max() < 1e-6  # stamps are integer nanoseconds
    for f in ('position', 'orientation', 'force', 'torque', 'grasp_status'):
        assert np.array_equal(getattr(back, f), getattr(w, f)), f
    assert np.allclose(back.gripper_width, w.gripper_width, atol=1e-7)


def test_inconsistent_window_is_refused():
    m = window_to_msg(_window(), 1, 'base')
    m.force = m.force[:-1]
    with pytest.raises(WindowFormatError, match='force'):
        msg_to_window(m)


def test_a_window_longer_than_any_window_may_be_is_refused_before_it_is_read():
    from kroco_ros.core.recognition.segmentation import WINDOW_SAMPLES_CAP

    m = ContactWindow()
    m.t = bytes(8 * (WINDOW_SAMPLES_CAP + 1))
    with pytest.raises(
        WindowFormatError, match=f'more than a window may hold \\({WINDOW_SAMPLES_CAP}'
    ):
        msg_to_window(m)


def test_any_window_message_decodes_or_is_refused_in_one_line():
    """Issue 20 item 7: arrays of any lengths and values in a ContactWindow message."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    seen = {'read': 0, 'refused': 0}
    value = st.floats(allow_nan=True, allow_infinity=True)

    offsets = st.lists(st.sampled_from([0, 0, 0, 0, 0, 0, 0, -1, 1, 2]), min_size=6, max_size=6)

    @settings(
        max_examples=150,
        deadline=None,
        database=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(st.integers(0, 30), offsets, value)
    def check(n, off, x):
        # Each array of the right length for n samples, or off by a little.
        sizes = [max(0, k * n + d * (d != 0)) for k, d in zip((1, 3, 4, 3, 3, 1), off)]
        m = ContactWindow()
        m.t = [float(i) for i in range(sizes[0])]
        m.position, m.orientation = [x] * sizes[1], [x] * sizes[2]
        m.force, m.torque = [x] * sizes[3], [x] * sizes[4]
        m.gripper_width = [0.5] * sizes[5]
        m.grasp_status = [1] * sizes[5]
        text = ''
        try:
            w = msg_to_window(m)
        except WindowFormatError as e:
            text = str(e)
        if text:
            assert '\n' not in text and len(text) < 200
            seen['refused'] += 1
        else:
            assert len(w) == sizes[0] and w.position.shape == (sizes[0], 3)
            seen['read'] += 1

    check()
    assert seen['read'] > 10 and seen['refused'] > 10, seen


@pytest.mark.parametrize('frame_id', ['', 'b', 'base', 'base_link', 'a' * 17])
def test_driver_encoding_is_what_rclpy_reads(frame_id):
    from kroco_ros.messages.convert import SensorEncoder

    enc = SensorEncoder(frame_id)
    ns = 1_765_000_000_123_456_789
    f, m = (1.5, -2.25, 3e-7), (-0.1, 0.2, 1e3)
    w = deserialize_message(enc.wrench(ns, f, m), WrenchStamped)
    assert (w.header.stamp.sec, w.header.stamp.nanosec) == (1_765_000_000, 123_456_789)
    assert w.header.frame_id == frame_id
    got = w.wrench
    assert (got.force.x, got.force.y, got.force.z) == f
    assert (got.torque.x, got.torque.y, got.torque.z) == m
    p, q = (0.4, -0.5, 0.6), (0.0, 0.6, 0.0, 0.8)
    pose = deserialize_message(enc.pose(ns + 1, p, q), PoseStamped)
    assert pose.header.stamp.nanosec == 123_456_790 and pose.header.frame_id == frame_id
    pp, po = pose.pose.position, pose.pose.orientation
    assert (pp.x, pp.y, pp.z, po.x, po.y, po.z, po.w) == p + q
    g = deserialize_message(enc.gripper(ns, 0.0625, -2), GripperState)
    assert (g.width, g.grasp_status, g.header.frame_id) == (0.0625, -2, frame_id)
    # and what the segmenter's fast decoders read from them
    assert decode_wrench(enc.wrench(ns, f, m)) == (ns, f, m)
    assert decode_pose(enc.pose(ns, p, q)) == (ns, p, q)
    assert decode_gripper(enc.gripper(ns, 0.0625, 1)) == (ns, 0.0625, 1)
