"""A rosbag2 of a stream of samples (simulated teaching, `kroco simulate --bag`): the
contract's sensor topics and annotations, as the live driver would publish them, written
without ROS (through this package's writer).

Stamps are the samples' times (simulated time since the first demonstration began);
`wrench`, `pose` and `gripper` of one sample share a stamp (docs/contract.md);
`joint_states` is thinned to `joint_state_rate_hz`, like the driver's.
"""

from __future__ import annotations

from pathlib import Path

from ..messages.topics import (
    ANNOTATIONS,
    CONTRACT_TOPICS,
    GRIPPER,
    JOINT_STATES,
    POSE,
    SENSOR_TOPICS,
    WRENCH,
)
from .typestore import kroco_typestore
from .writer import BagWriter

#: The topics written, in this order, with their contract types.
TOPICS = {t: CONTRACT_TOPICS[t] for t in (*SENSOR_TOPICS, JOINT_STATES, ANNOTATIONS)}


class StreamBag:
    """Write a stream of simulated samples (and annotations) to a new bag at `path`."""

    def __init__(
        self,
        path: str | Path,
        rate_hz: float,
        joint_names: list[str],
        frame_id: str = 'base',
        joint_state_rate_hz: float = 50.0,
        storage: str = 'mcap',
    ):
        self.store = kroco_typestore()
        self.writer = BagWriter(path, storage)
        self.cid = {name: self.writer.add_topic(name, t) for name, t in TOPICS.items()}
        self.frame_id = frame_id
        self.joint_names = list(joint_names)
        self.js_every = max(1, round(rate_hz / joint_state_rate_hz))
        self.k = 0
        T = self.store.types
        self._T = T
        self._Time = T['builtin_interfaces/msg/Time']
        self._Header = T['std_msgs/msg/Header']
        self._Vector3 = T['geometry_msgs/msg/Vector3']

    def _header(self, t: float):
        ns = int(round(t * 1e9))
        return self._Header(stamp=self._time(ns), frame_id=self.frame_id)

    def _time(self, ns: int):
        return self._Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _put(self, topic: str, t: float, msg) -> None:
        data = self.store.serialize_cdr(msg, TOPICS[topic])
        self.writer.write(self.cid[topic], int(round(t * 1e9)), bytes(data))

    def write_sample(self, t: float, pose, wrench, gripper, joints=None) -> None:
        """One sample stamped t, one argument per message the driver publishes: pose
        (position, orientation x y z w), wrench (force, torque), gripper (width, grasp
        status) and joints (positions, velocities, efforts; None: no joint_states), the
        latter thinned to joint_state_rate_hz."""
        import numpy as np

        (position, orientation), (force, torque), (width, status) = pose, wrench, gripper

        T, V = self._T, self._Vector3
        h = self._header(t)
        wrench = T['geometry_msgs/msg/Wrench'](
            force=V(x=float(force[0]), y=float(force[1]), z=float(force[2])),
            torque=V(x=float(torque[0]), y=float(torque[1]), z=float(torque[2])),
        )
        self._put(WRENCH, t, T['geometry_msgs/msg/WrenchStamped'](header=h, wrench=wrench))
        pose = T['geometry_msgs/msg/Pose'](
            position=T['geometry_msgs/msg/Point'](
                x=float(position[0]), y=float(position[1]), z=float(position[2])
            ),
            orientation=T['geometry_msgs/msg/Quaternion'](
                x=float(orientation[0]),
                y=float(orientation[1]),
                z=float(orientation[2]),
                w=float(orientation[3]),
            ),
        )
        self._put(POSE, t, T['geometry_msgs/msg/PoseStamped'](header=h, pose=pose))
        self._put(
            GRIPPER,
            t,
            T['kroco_msgs/msg/GripperState'](
                header=h, width=float(width), grasp_status=int(status)
            ),
        )
        if joints is not None and self.k % self.js_every == 0:
            joint_position, joint_velocity, joint_effort = joints
            self._put(
                JOINT_STATES,
                t,
                T['sensor_msgs/msg/JointState'](
                    header=h,
                    name=self.joint_names,
                    position=np.asarray(joint_position, dtype=np.float64),
                    velocity=np.asarray(joint_velocity, dtype=np.float64),
                    effort=np.asarray(joint_effort, dtype=np.float64),
                ),
            )
        self.k += 1

    def write_annotation(
        self,
        demo_id: int,
        skill: str,
        start: float,
        end: float,
        tool: str,
        environment: str,
        stamp: float,
    ) -> None:
        ns = int(round(stamp * 1e9))
        msg = self._T['kroco_msgs/msg/SkillAnnotation'](
            header=self._Header(stamp=self._time(int(round(end * 1e9))), frame_id=self.frame_id),
            demo_id=int(demo_id),
            skill=skill,
            start=self._time(int(round(start * 1e9))),
            end=self._time(int(round(end * 1e9))),
            tool=tool,
            environment=environment,
        )
        data = self.store.serialize_cdr(msg, TOPICS[ANNOTATIONS])
        self.writer.write(self.cid[ANNOTATIONS], ns, bytes(data))

    def close(self) -> None:
        self.writer.close()

    def __enter__(self) -> StreamBag:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
