"""What the recorder and the player share on rclpy's side: the message class of a type
name and the QoS a topic's publishers offer (the graph's own profiles: messages/qos.py)."""

from __future__ import annotations

import importlib

from .errors import BagContentError


def msg_class(msgtype: str):
    """The rosidl Python class of 'pkg/msg/Name' (rclpy needs it for the type support,
    also for raw CDR publishing and subscribing)."""
    pkg, _, name = msgtype.replace('/msg/', '/').partition('/')
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError):
        raise BagContentError(
            f'message type {msgtype} is not installed (no Python module '
            f'{pkg}.msg.{name}); it cannot be published'
        ) from None


def offered_qos(node, topic: str) -> list:
    """The publishers' offered QoS on `topic`, as rosbags Qos (what rosbag2 stores)."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    out = []
    for info in node.get_publishers_info_by_topic(topic):
        q = info.qos_profile

        def t(d):
            ns = d.nanoseconds
            return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

        out.append(
            Qos(
                QosHistory(int(q.history)),
                int(q.depth),
                QosReliability(int(q.reliability)),
                QosDurability(int(q.durability)),
                t(q.deadline),
                t(q.lifespan),
                QosLiveliness(int(q.liveliness)),
                t(q.liveliness_lease_duration),
                bool(q.avoid_ros_namespace_conventions),
            )
        )
    return out
