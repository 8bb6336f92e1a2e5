"""A small recording of every contract topic, serialized by rclpy (the bytes the nodes
publish), for the bag tests of every tier."""

from __future__ import annotations

from kroco_ros.bags.writer import BagWriter
from kroco_ros.messages.topics import CONTRACT_TOPICS

RATE = 100.0
T0_NS = 1_700_000_000_000_000_000


def _stamp(msg_header, ns):
    msg_header.stamp.sec, msg_header.stamp.nanosec = divmod(ns, 1_000_000_000)
    msg_header.frame_id = 'base'


def _force(k):
    """Free motion with two contacts: 2 N+ from sample 50 to 120 and from 200 to 260."""
    return 6.0 + 0.01 * k if (50 <= k < 120 or 200 <= k < 260) else 0.2


def contract_messages(n=300):
    """(topic, log time, rclpy message) for every contract topic, serialized by rclpy:
    the same bytes the nodes publish."""
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from sensor_msgs.msg import JointState

    from kroco_msgs.msg import (
        ContactWindow,
        GripperState,
        SkillAnnotation,
        SkillCorrection,
        SkillLabel,
    )

    out = []
    for k in range(n):
        ns = T0_NS + int(k * 1e9 / RATE)
        w = WrenchStamped()
        _stamp(w.header, ns)
        w.wrench.force.z = _force(k)
        w.wrench.torque.y = 0.01
        p = PoseStamped()
        _stamp(p.header, ns)
        p.pose.position.x = 0.4 + 1e-4 * k
        p.pose.orientation.w = 1.0
        g = GripperState()
        _stamp(g.header, ns)
        g.width = 0.25
        g.grasp_status = GripperState.HOLDING if k > 150 else GripperState.NO_OBJECT
        j = JointState()
        _stamp(j.header, ns)
        j.name = [f'joint{i}' for i in range(7)]
        j.position = [0.1 * i + 1e-3 * k for i in range(7)]
        # Non-empty: rclpy's serialize_message pads a JointState with empty sequences with
        # 8 stray bytes (a publish sends the right 52); real drivers fill all three.
        j.velocity = [0.0] * 7
        j.effort = [0.5] * 7
        log = ns + 200_000
        out += [
            ('/wrench', log, w),
            ('/pose', log + 1, p),
            ('/gripper', log + 2, g),
            ('/joint_states', log + 3, j),
        ]
    cw = ContactWindow()
    _stamp(cw.header, T0_NS + 10**9)
    cw.id = 7
    cw.start.sec, cw.end.sec = 1, 2
    cw.t = [0.0, 0.01, 0.02]
    cw.position = [0.5] * 9
    cw.orientation = [0.0, 0.0, 0.0, 1.0] * 3
    cw.force = [1.0] * 9
    cw.torque = [0.1] * 9
    cw.gripper_width = [0.5] * 3
    cw.grasp_status = [1, 0, -1]
    lab = SkillLabel(
        window_id=7,
        skill='press',
        confidence=0.75,
        skills=['touch', 'press'],
        probabilities=[0.25, 0.75],
        model_version=3,
    )
    cor = SkillCorrection(window_id=7, skill='touch')
    ann = SkillAnnotation(demo_id=1, skill='press', tool='peg', environment='table')
    ann.start.sec, ann.end.sec = T0_NS // 10**9, T0_NS // 10**9 + 1
    t = T0_NS + 2 * 10**9
    out += [
        ('/contact_windows', t, cw),
        ('/skill_labels', t + 1, lab),
        ('/skill_corrections', t + 2, cor),
        ('/annotations', t + 3, ann),
    ]
    out.sort(key=lambda m: m[1])
    return out


def write_bag(path, storage='mcap', messages=None, **kw):
    from rclpy.serialization import serialize_message

    messages = contract_messages() if messages is None else messages
    written = []
    with BagWriter(path, storage, **kw) as w:
        cids = {}
        for topic, t, msg in messages:
            if topic not in cids:
                cids[topic] = w.add_topic(topic, CONTRACT_TOPICS[topic.lstrip('/')])
            # Serialized once: rclpy leaves alignment padding uninitialised, so two
            # serializations of one message need not be equal bytes.
            data = serialize_message(msg)
            w.write(cids[topic], t, data)
            written.append(data)
    write_bag.data = written
    return messages
