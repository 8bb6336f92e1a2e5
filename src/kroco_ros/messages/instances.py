"""kroco_msgs/SkillInstance <-> core.instances.SkillInstance, NaN kept as NaN.

The message's `unknown` holds "name: why" strings; the core's a mapping name -> why. The
header stamp says when the instance was made: the core instance does not keep it."""

from __future__ import annotations

import array
import time

import numpy as np

from kroco_ros.core.instances import PARAMETERS, SkillInstance
from kroco_ros.core.instances.instance import SCALARS
from kroco_ros.core.skills import skill_id

from .convert import ns_to_time, time_to_ns


class InstanceMessageError(ValueError):
    """A SkillInstance message whose fields do not fit together."""


def instance_to_msg(inst: SkillInstance, stamp_ns: int | None = None):
    """The message of `inst`, stamped `stamp_ns` (default: now)."""
    from kroco_msgs.msg import SkillInstance as Msg

    m = Msg()
    m.header.stamp = ns_to_time(time.time_ns() if stamp_ns is None else stamp_ns)
    m.header.frame_id = inst.frame_id
    m.window_id = inst.window_id
    m.skill = inst.skill
    m.corrected = inst.corrected
    m.model_version = inst.model_version
    m.start = ns_to_time(inst.start_ns)
    m.end = ns_to_time(inst.end_ns)
    p, o = m.task_frame.position, m.task_frame.orientation
    p.x, p.y, p.z = inst.task_position.tolist()
    o.x, o.y, o.z, o.w = inst.task_orientation.tolist()
    for name in ('contact_normal', 'motion_direction', 'rotation_axis'):
        v = getattr(m, name)
        v.x, v.y, v.z = getattr(inst, name).tolist()
    for name in SCALARS:
        setattr(m, name, float(getattr(inst, name)))
    m.path = array.array('d', np.ascontiguousarray(inst.path, dtype=np.float64).ravel().tobytes())
    m.path_t = array.array('d', np.ascontiguousarray(inst.path_t, dtype=np.float64).tobytes())
    m.grasp_start = inst.grasp_start
    m.grasp_end = inst.grasp_end
    m.unknown = [f'{k}: {v}' for k, v in inst.unknown.items()]
    return m


def msg_to_instance(m) -> SkillInstance:
    """The core instance of a message. InstanceMessageError for a path that is no list
    of points, a path_t of another length, an unknown skill or an `unknown` entry that
    names no parameter."""
    path = np.asarray(m.path, dtype=np.float64)
    if path.size % 3:
        raise InstanceMessageError(f'path has {path.size} values, not a multiple of 3')
    path_t = np.asarray(m.path_t, dtype=np.float64)
    if len(path_t) * 3 != path.size:
        raise InstanceMessageError(
            f'path has {path.size // 3} points but path_t {len(path_t)} times'
        )
    unknown = {}
    for entry in m.unknown:
        name, _, why = str(entry).partition(': ')
        if name not in PARAMETERS:
            raise InstanceMessageError(f'unknown entry {entry[:60]!r} names no parameter')
        unknown[name] = why
    try:
        skill = skill_id(m.skill)
    except ValueError as e:
        raise InstanceMessageError(str(e)) from None
    p, o = m.task_frame.position, m.task_frame.orientation

    def vec(v) -> np.ndarray:
        return np.array([v.x, v.y, v.z])

    return SkillInstance(
        window_id=m.window_id,
        skill=skill,
        start_ns=time_to_ns(m.start),
        end_ns=time_to_ns(m.end),
        corrected=m.corrected,
        model_version=m.model_version,
        frame_id=m.header.frame_id,
        task_position=np.array([p.x, p.y, p.z]),
        task_orientation=np.array([o.x, o.y, o.z, o.w]),
        contact_normal=vec(m.contact_normal),
        motion_direction=vec(m.motion_direction),
        rotation_axis=vec(m.rotation_axis),
        force=m.force,
        hold_s=m.hold_s,
        torque=m.torque,
        threshold=m.threshold,
        distance=m.distance,
        angle=m.angle,
        duration_s=m.duration_s,
        time_limit_s=m.time_limit_s,
        path=path.reshape(-1, 3),
        path_t=path_t,
        grasp_start=m.grasp_start,
        grasp_end=m.grasp_end,
        unknown=unknown,
    )
