"""The teleoperation mapping (core/teleop.py): an axis drives its joint within the limit,
and no input for the timeout, or the deadman let go, is zero."""

import pytest

from kroco_ros.core.teleop import KEYS, Teleop, TeleopMapping, key_axes


def test_an_axis_drives_its_joint_within_the_limit_and_the_dead_zone_is_zero():
    t = Teleop(TeleopMapping(axes=(1, 0), joints=(5, 6), scale=(0.5, -2.0), velocity_limit=0.8))
    t.input(0.0, [0.5, 1.0])
    v = t.command(0.05)
    assert v[5] == pytest.approx(0.5) and v[6] == pytest.approx(-0.8), 'clipped to 0.8'
    assert all(x == 0 for i, x in enumerate(v) if i not in (5, 6))
    t.input(0.1, [0.01, float('nan')])  # rest within the dead zone, a NaN axis
    assert t.command(0.1) == [0.0] * 7 and t.live
    t.input(0.2, [0.0])  # a Joy with fewer axes than mapped: the missing ones are 0
    assert t.command(0.2) == [0.0] * 7


def test_no_input_for_the_timeout_or_the_deadman_let_go_is_zero():
    t = Teleop(TeleopMapping(deadman_button=2, timeout_s=0.15))
    assert t.command(0.0) == [0.0] * 7 and t.reason == 'no input yet'
    t.input(1.0, [0.0, 1.0], [0, 0, 1])
    assert t.command(1.1)[5] == pytest.approx(0.5)
    assert t.command(1.16) == [0.0] * 7 and 'no input for 0.15 s' in t.reason
    t.input(2.0, [0.0, 1.0], [0, 0, 0])
    assert t.command(2.0) == [0.0] * 7 and 'deadman' in t.reason
    t.input(2.1, [0.0, 1.0], [1])  # too few buttons: not held
    assert t.command(2.1) == [0.0] * 7


def test_keys_stand_for_full_deflections_and_a_bad_mapping_is_refused():
    m = TeleopMapping()
    assert key_axes('w', m) == [0.0, 1.0] and key_axes('\x1b[C', m) == [-1.0, 0.0]
    assert key_axes(' ', m) is None and len(KEYS) == 8
    with pytest.raises(ValueError, match='one entry per driven joint'):
        TeleopMapping(axes=(1,), joints=(5, 6), scale=(0.5, 0.5))
    with pytest.raises(ValueError, match='indices of the arm joints'):
        TeleopMapping(joints=(5, 7))


def test_a_wrench_gets_the_pose_of_its_own_stamp_whatever_came_after():
    """core/poses.py: the pose by the wrench's stamp (a shared-stamp driver), else the
    latest (a real arm's pose stamps)."""
    from kroco_ros.core.poses import RecentPoses

    poses = RecentPoses(keep=3)
    assert poses.for_stamp(5) is None
    for ns in (10, 20, 30, 40):
        poses.add(ns, f'pose {ns}')
    assert poses.for_stamp(30) == 'pose 30', 'the next sample taken first: still its own'
    assert poses.for_stamp(25) == 'pose 40' and poses.for_stamp(10) == 'pose 40', 'else latest'
