"""The segmenter node conditions the wrench by its parameters: a payload file removes a
tool's weight while the tool turns, and a payload identified the other way round
(driver compensating or not) is refused at start-up."""

import numpy as np
import pytest

pytest.importorskip('rclpy')

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from kroco_msgs.msg import ContactWindow, GripperState
from kroco_ros.core.conditioning import Payload, PayloadError
from kroco_ros.messages.convert import msg_to_window, ns_to_time
from kroco_ros.nodes.segmenter import Segmenter
from support.rosutil import final_only, spin_until, wait_for_subscribers

T0 = 1_765_000_000 * 10**9
RATE = 200.0
PAYLOAD = Payload(1.5, (0.0, 0.01, 0.1), (0.3, -0.2, 0.5), (0.02, 0.01, -0.01))


def _node(ctx, tmp_path, **params):
    path = tmp_path / 'payload.yaml'
    PAYLOAD.save(path)
    values = {'compensate_payload': True, 'payload_file': str(path), **params}
    overrides = [Parameter(k, value=v) for k, v in values.items()]
    return Segmenter(context=ctx, parameter_overrides=overrides)


def test_the_segmenter_subtracts_the_payload_of_its_file_while_the_tool_turns(
    ros_context, tmp_path
):
    import rclpy

    seg = _node(ros_context, tmp_path, filter_cutoff_hz=20.0, filter_rate_hz=RATE)
    node = rclpy.create_node('feeder', context=ros_context)
    pubs = {
        'wrench': node.create_publisher(WrenchStamped, 'wrench', 1000),
        'pose': node.create_publisher(PoseStamped, 'pose', 1000),
        'gripper': node.create_publisher(GripperState, 'gripper', 1000),
    }
    windows = []
    node.create_subscription(ContactWindow, 'contact_windows', final_only(windows.append), 100)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(seg)
    ex.add_node(node)
    try:
        assert wait_for_subscribers(ex, list(pubs.values()))
        assert spin_until(ex, lambda: node.count_publishers('contact_windows') > 0)
        t = np.arange(0, 4.0, 1 / RATE)
        angle = 1.2 * t / t[-1]  # the tool tilts by 70 degrees about x
        q = np.stack([np.sin(angle / 2), 0 * t, 0 * t, np.cos(angle / 2)], axis=1)
        f, m = PAYLOAD.wrench(q)
        contact = ((t > 1.0) & (t < 1.5)) | ((t > 2.5) & (t < 3.0))
        f[contact, 2] += 6.0
        for k in range(len(t)):
            stamp = ns_to_time(T0 + int(k * 1e9 / RATE))
            w = WrenchStamped()
            w.header.stamp = stamp
            w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = map(float, f[k])
            w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = map(float, m[k])
            p = PoseStamped()
            p.header.stamp = stamp
            p.pose.orientation.x, p.pose.orientation.w = float(q[k, 0]), float(q[k, 3])
            g = GripperState()
            g.header.stamp = stamp
            g.grasp_status = GripperState.HOLDING
            pubs['gripper'].publish(g)
            pubs['wrench'].publish(w)
            pubs['pose'].publish(p)
            if k % 20 == 0:
                ex.spin_once(timeout_sec=0)
        # Every sample segmented (the join holds the newest until a later message) and every
        # window published received: none is on its way.
        assert spin_until(
            ex, lambda: seg.stream.samples == len(t) - 1 and len(windows) == seg.windows, 10.0
        ), (seg.stream.samples, len(t), len(windows), seg.windows)
        got = [msg_to_window(w) for w in windows]
        # Without compensation the 15 N weight would be one contact from start to end.
        assert len(got) == 2
        for w, start in zip(got, (1.0, 2.5)):
            assert abs(w.t[0] - T0 * 1e-9 - start) < 0.03 and abs(w.duration - 0.5) < 0.05
    finally:
        ex.shutdown()
        seg.destroy_node()
        node.destroy_node()


def test_a_payload_identified_without_the_driver_compensating_is_refused_with_it(
    ros_context, tmp_path
):
    with pytest.raises(PayloadError, match='twice'):
        _node(ros_context, tmp_path, driver_subtracts_payload=True)
