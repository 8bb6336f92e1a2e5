"""The driver node in-process: shared stamps on the sensor topics, annotations, bad parameters."""

import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from kroco_msgs.msg import GripperState, SkillAnnotation
from kroco_ros.messages.convert import time_to_ns
from kroco_ros.nodes.driver import Driver
from support.rosutil import spin_until


def _params(**kw):
    base = dict(
        rate_hz=100.0, skills=['press'], seed=2, realtime=True, start_delay_s=0.5, repeat=False
    )
    base.update(kw)
    return [Parameter(k, value=v) for k, v in base.items()]


def test_sensor_topics_share_stamps_and_the_teacher_annotates(ros_context):
    import rclpy

    driver = Driver(context=ros_context, parameter_overrides=_params())
    peer = rclpy.create_node('peer', context=ros_context)
    got = {k: [] for k in ('wrench', 'pose', 'gripper', 'joint_states', 'annotations')}
    for topic, typ in (
        ('wrench', WrenchStamped),
        ('pose', PoseStamped),
        ('gripper', GripperState),
        ('joint_states', JointState),
        ('annotations', SkillAnnotation),
    ):
        peer.create_subscription(typ, topic, got[topic].append, 1000)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(driver)
    ex.add_node(peer)
    try:
        assert spin_until(ex, lambda: len(got['annotations']) >= 1, 120)
        assert spin_until(ex, driver.done.is_set, 30)
        # The last samples on their way: until each sensor topic has all that was published.
        spin_until(
            ex, lambda: min(len(got[k]) for k in ('wrench', 'pose', 'gripper')) >= driver.published
        )
    finally:
        driver.close()
        ex.shutdown()
        driver.destroy_node()
        peer.destroy_node()
    stamps = {
        k: [time_to_ns(m.header.stamp) for m in got[k]] for k in ('wrench', 'pose', 'gripper')
    }
    assert stamps['wrench'] == stamps['pose'] == stamps['gripper']
    assert len(stamps['wrench']) == driver.published
    steps = {b - a for a, b in zip(stamps['wrench'], stamps['wrench'][1:])}
    assert steps == {10_000_000}, 'one sample every 10 ms at 100 Hz'
    assert all(m.header.frame_id == 'base' for m in got['wrench'][:5])
    a = got['annotations'][0]
    assert a.skill == 'press' and a.tool and a.environment
    assert stamps['wrench'][0] < time_to_ns(a.start) < time_to_ns(a.end) <= stamps['wrench'][-1]

    # During the annotated press the wrist feels a clear force, outside it much less.
    def fz(m):
        f = m.wrench.force
        return (f.x**2 + f.y**2 + f.z**2) ** 0.5

    inside = [
        fz(m)
        for m in got['wrench']
        if time_to_ns(a.start) <= time_to_ns(m.header.stamp) <= time_to_ns(a.end)
    ]
    assert max(inside) > 2.0
    js = got['joint_states'][0]
    assert len(js.name) == len(js.position) == len(js.velocity) >= 7


def test_unknown_skill_is_refused_at_start(ros_context):
    with pytest.raises(
        ValueError,
        match=r"^parameter skills = \['juggle'\]: must be a list of 1 to 1000 skills \(touch, "
        r".*\); item 0 \('juggle'\) is not$",
    ):
        Driver(context=ros_context, parameter_overrides=_params(skills=['juggle']))
