"""core.gripper: grasp status from finger JointStates, with and without efforts; and the
sensor inputs' decoding of what real drivers publish (messages.sensors)."""

import math

import pytest

from kroco_ros.core.gripper import HOLDING, MOVING, NO_OBJECT, FingerGripper, FingerParams
from kroco_ros.messages.sensors import ProfileError, SensorConfig, SensorInput

J = ('fr3_finger_joint1', 'fr3_finger_joint2')


def _run(gripper, openings, efforts=None, dt_ns=50_000_000):
    out = []
    for k, o in enumerate(openings):
        eff = [] if efforts is None else [efforts[k] / 2] * 2
        out.append(gripper.update(k * dt_ns, list(J), [o / 2, o / 2], eff))
    return out


def test_franka_without_effort_width_alone_tells_the_grasp():
    # open, closing (20 Hz), stopped on a 3 cm object, opening again, open
    openings = [0.08, 0.08, 0.06, 0.04, 0.03, 0.03, 0.03, 0.05, 0.08, 0.08]
    got = _run(FingerGripper(), openings)
    assert [s for _, s in got] == [
        NO_OBJECT, NO_OBJECT, MOVING, MOVING, MOVING, HOLDING, HOLDING, MOVING, MOVING, NO_OBJECT
    ]  # fmt: skip
    assert got[0][0] == 0.0 and got[5][0] == pytest.approx(1 - 0.03 / 0.08)


def test_with_effort_a_gripper_closed_on_nothing_holds_nothing():
    g = FingerGripper(FingerParams(closed_width=0.002, holding_effort=5.0))
    got = _run(g, [0.08, 0.03, 0.03, 0.0, 0.0], efforts=[0, 0, 20.0, 0, 20.0])
    assert [s for _, s in got] == [NO_OBJECT, MOVING, HOLDING, MOVING, NO_OBJECT]


def test_missing_finger_joints_are_an_error_not_a_guess():
    with pytest.raises(ValueError, match='fr3_finger_joint2'):
        FingerGripper().update(0, ['fr3_finger_joint1'], [0.01], [])


def test_sensor_config_rejects_bad_parameters_readably():
    with pytest.raises(ProfileError, match='gripper_source'):
        SensorConfig.from_parameters({'gripper_source': 'robotiq'})
    with pytest.raises(ProfileError, match='wrench_frame'):
        SensorConfig.from_parameters({'wrench_frame': 'tool0'})
    with pytest.raises(ProfileError, match='unknown segmenter parameter'):
        SensorConfig.from_parameters({'wrench_topik': 'x'})


def test_sensor_input_decodes_what_real_drivers_publish():
    pytest.importorskip('rclpy')
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from kroco_ros.messages.convert import decode_wrench_frame, ns_to_time

    cfg = SensorConfig.from_parameters({'gripper_source': 'joint_states'})
    inp = SensorInput(cfg)
    w = WrenchStamped()
    w.header.frame_id = 'fr3_link8'
    w.wrench.force.z = 3.5
    assert decode_wrench_frame(serialize_message(w))[3] == 'fr3_link8'
    w.header.frame_id = ''
    assert decode_wrench_frame(serialize_message(w))[3] == ''
    windows = []
    for k in range(100):
        ns = 1_000_000_000 + k * 10_000_000
        if k % 5 == 0:
            js = JointState()
            js.header.stamp = ns_to_time(ns - 1_000_000)
            js.name = list(J)
            js.position = [0.015, 0.015]
            windows += inp.handle('gripper', serialize_message(js))
        w.header.stamp = ns_to_time(ns)
        w.wrench.force.z = 3.5 if 20 <= k < 60 else 0.0
        windows += inp.handle('wrench', serialize_message(w))
        if k % 2 == 0:
            p = PoseStamped()
            p.header.stamp = ns_to_time(ns + 3_000_000)
            p.pose.orientation.w = 1.0
            windows += inp.handle('pose', serialize_message(p))
    windows += inp.stream.flush()
    assert inp.stream.warnings() == []
    (win,) = windows
    assert len(win) == 40 and (win.grasp_status == HOLDING).all()
    assert math.isclose(win.gripper_width[0], 1 - 0.03 / 0.08, rel_tol=1e-6)


def test_an_unknown_grasp_with_nan_width_is_legal_through_windows_and_datasets(tmp_path):
    pytest.importorskip('rclpy')
    import numpy as np

    from kroco_ros.core.recognition.corrections import CorrectionStore
    from kroco_ros.core.recognition.dataset import read_dataset
    from kroco_ros.core.recognition.features import extract
    from kroco_ros.core.recognition.join import JoinParams
    from kroco_ros.core.recognition.stream import StreamSegmenter
    from kroco_ros.messages.convert import msg_to_window, window_to_msg

    seg = StreamSegmenter(join=JoinParams(gripper=False), epoch_ns=None)
    windows = []
    for k in range(300):
        ns = 2_000_000_000 + k * 4_000_000
        windows += seg.add_pose(ns, (0.001 * k, 0, 0), (0, 0, 0, 1))
        windows += seg.add_wrench(ns, (0, 0, 5.0 if 50 <= k < 200 else 0.0), (0, 0, 0))
    windows += seg.flush()
    (w,) = windows
    w = msg_to_window(window_to_msg(w, 1, 'base', seg.epoch_ns))
    assert np.isnan(w.gripper_width).all() and (w.grasp_status == -2).all()
    assert w.finite_mask().all()  # the classifier takes it
    store = CorrectionStore(tmp_path / 'corrections.sqlite')
    store.add(w, extract(w), 'press', window_id=1)
    store.export(tmp_path / 'c.h5')  # a correction leaves as a KROCO-layout dataset
    store.close()
    (it,) = read_dataset(tmp_path / 'c.h5').interactions
    assert (it.samples.grasp_status == -2).all() and np.isnan(it.samples.gripper_width).all()
    # a NaN width with a known grasp is still refused
    assert not w.__class__(*(getattr(w, f) for f in (
        't', 'position', 'orientation', 'force', 'torque', 'gripper_width'
    )), np.full(len(w), -1, np.int8)).finite_mask().any()  # fmt: skip
