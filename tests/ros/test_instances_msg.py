"""kroco_msgs/SkillInstance <-> the core's SkillInstance: exact both ways, NaN kept."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from kroco_msgs.msg import SkillInstance as Msg
from kroco_ros.core.instances import SkillInstance
from kroco_ros.messages.instances import InstanceMessageError, instance_to_msg, msg_to_instance


def _instance() -> SkillInstance:
    return SkillInstance(
        window_id=7,
        skill='press_and_slide',
        start_ns=1_700_000_000_123_456_789,
        end_ns=1_700_000_004_000_000_001,
        corrected=True,
        model_version=3,
        frame_id='base',
        task_position=[0.5, -0.1, 0.02],
        task_orientation=[0.0, 0.0, 0.38268343236508984, 0.9238795325112867],
        contact_normal=[0.0, 0.0, 1.0],
        motion_direction=[0.6, 0.8, 0.0],
        force=9.81,
        hold_s=float('nan'),
        distance=0.1234567890123,
        duration_s=4.0,
        time_limit_s=17.0,
        path=np.arange(12.0).reshape(4, 3) * 1e-3,
        path_t=[0.0, 0.5, 1.0, 1.5],
        grasp_start=-1,
        grasp_end=-2,
        unknown={'motion_direction': 'a reason: with a colon'},
    )


def test_an_instance_survives_the_message_both_ways_with_its_nans():
    inst = _instance()
    m = instance_to_msg(inst, stamp_ns=5)
    wire = deserialize_message(serialize_message(m), Msg)
    back = msg_to_instance(wire)
    assert back == inst
    assert math.isnan(back.hold_s) and math.isnan(back.torque)
    assert list(wire.unknown) == ['motion_direction: a reason: with a colon']
    assert wire.header.frame_id == 'base' and wire.header.stamp.nanosec == 5


def test_a_message_whose_path_does_not_fit_is_refused():
    m = instance_to_msg(_instance(), stamp_ns=0)
    m.path_t = [0.0, 1.0]
    with pytest.raises(InstanceMessageError, match='4 points but path_t 2'):
        msg_to_instance(m)
    m = instance_to_msg(_instance(), stamp_ns=0)
    m.unknown = ['nothing: here']
    with pytest.raises(InstanceMessageError, match='names no parameter'):
        msg_to_instance(m)
