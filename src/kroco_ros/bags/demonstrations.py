"""Force-policy demonstrations to and from rosbag2 recordings.

A recording of teaching holds `wrench`, `pose` (the sensor pose), `joint_states` and the
teacher's `joint_velocity_commands` (std_msgs/Float64MultiArray), as the live graph has
them. Every wrench message is one sample: the latest pose, joint state and command before
it are held (a command older than `command_timeout_s` counts as zero, as the driver
executes it). Demonstrations are split where the wrench stream pauses for more than
`gap_s`. The sensor's bias is not in a recording: the demonstrations count the sensor as
zeroed with nothing mounted (tare None) unless one is given.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..core.policy.force_policy import Demonstration
from ..messages.topics import CONTRACT_TOPICS, JOINT_STATES, JOINT_VELOCITY_COMMANDS, POSE, WRENCH
from .reader import BagReader
from .typestore import kroco_typestore
from .writer import BagWriter

TOPICS = {t: CONTRACT_TOPICS[t] for t in (WRENCH, POSE, JOINT_STATES, JOINT_VELOCITY_COMMANDS)}


class BagDemonstrationError(Exception):
    """A recording that holds no usable demonstrations (one clear line)."""


def _stamp_ns(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def read_bag_demonstrations(
    path: str | Path, gap_s: float = 1.0, command_timeout_s: float = 0.1
) -> tuple[list[Demonstration], float]:
    """(demonstrations, sample rate [Hz]) from a recording."""
    reader = BagReader(path)
    store = kroco_typestore()
    have = {t.name.lstrip('/') for t in reader.info.topics}
    missing = [t for t in TOPICS if t not in have]
    if missing:
        raise BagDemonstrationError(f'{path}: no {", ".join(missing)} recorded')
    rows, pose, q, cmd, cmd_ns = [], None, None, None, -(10**18)
    for topic, log_ns, data in reader.messages(TOPICS):
        name = topic.lstrip('/')
        m: Any = store.deserialize_cdr(data, TOPICS[name])  # its class is known at run time only
        if name == POSE:
            p, o = m.pose.position, m.pose.orientation
            pose = [p.x, p.y, p.z, o.x, o.y, o.z, o.w]
        elif name == JOINT_STATES:
            q = list(m.position)
        elif name == JOINT_VELOCITY_COMMANDS:
            cmd, cmd_ns = list(m.data), log_ns
        elif pose is not None and q is not None:
            w = m.wrench
            c = cmd if cmd is not None and log_ns - cmd_ns <= command_timeout_s * 1e9 else None
            rows.append(
                (
                    _stamp_ns(m),
                    [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z],
                    pose,
                    q,
                    c if c is not None and len(c) == len(q) else [0.0] * len(q),
                )
            )
    if len(rows) < 2:
        raise BagDemonstrationError(f'{path}: fewer than two wrench samples with pose and joints')
    t = np.array([r[0] for r in rows], dtype=np.int64)
    cuts = np.flatnonzero(np.diff(t) > gap_s * 1e9) + 1
    demos = []
    for idx in np.split(np.arange(len(rows)), cuts):
        if len(idx) < 2:
            continue
        sel = [rows[i] for i in idx]
        demos.append(
            Demonstration(
                t=(t[idx] - t[idx[0]]) * 1e-9,
                wrench=np.array([r[1] for r in sel], dtype=float),
                pose=np.array([r[2] for r in sel], dtype=float),
                joint_position=np.array([r[3] for r in sel], dtype=float),
                command=np.array([r[4] for r in sel], dtype=float),
                tare=None,
            )
        )
    rate = 1e9 / float(np.median(np.diff(t)))
    return demos, rate


def write_bag_demonstrations(
    path: str | Path, demos: list[Demonstration], joint_names: list[str], gap_s: float = 2.0
) -> None:
    """Write demonstrations as a recording of the live graph would hold them, one after
    the other with `gap_s` between them (for recording-free tests and examples)."""
    store = kroco_typestore()
    T = store.types
    writer = BagWriter(path, 'mcap')
    cid = {name: writer.add_topic(name, typ) for name, typ in TOPICS.items()}
    V = T['geometry_msgs/msg/Vector3']
    offset = 0.0
    with writer:
        for d in demos:
            for k in range(len(d.t)):
                ns = round((offset + d.t[k]) * 1e9)
                stamp = T['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9)
                h = T['std_msgs/msg/Header'](stamp=stamp, frame_id='base')
                p = d.pose[k]
                pose = T['geometry_msgs/msg/PoseStamped'](
                    header=h,
                    pose=T['geometry_msgs/msg/Pose'](
                        position=T['geometry_msgs/msg/Point'](x=p[0], y=p[1], z=p[2]),
                        orientation=T['geometry_msgs/msg/Quaternion'](
                            x=p[3], y=p[4], z=p[5], w=p[6]
                        ),
                    ),
                )
                js = T['sensor_msgs/msg/JointState'](
                    header=h,
                    name=list(joint_names),
                    position=np.asarray(d.joint_position[k], float),
                    velocity=np.zeros(len(joint_names)),
                    effort=np.zeros(0),
                )
                w = d.wrench[k]
                wrench = T['geometry_msgs/msg/WrenchStamped'](
                    header=h,
                    wrench=T['geometry_msgs/msg/Wrench'](
                        force=V(x=w[0], y=w[1], z=w[2]), torque=V(x=w[3], y=w[4], z=w[5])
                    ),
                )
                # Command k is what the arm executed up to sample k: sent before it.
                layout = T['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
                cmd = T['std_msgs/msg/Float64MultiArray'](
                    layout=layout, data=np.asarray(d.command[k], float)
                )
                writer.write(
                    cid[JOINT_VELOCITY_COMMANDS],
                    ns - 1,
                    bytes(store.serialize_cdr(cmd, TOPICS[JOINT_VELOCITY_COMMANDS])),
                )
                for name, msg in ((POSE, pose), (JOINT_STATES, js), (WRENCH, wrench)):
                    writer.write(cid[name], ns, bytes(store.serialize_cdr(msg, TOPICS[name])))
            offset += d.t[-1] + gap_s
