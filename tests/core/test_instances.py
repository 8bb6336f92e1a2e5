"""Skill instances read from the shipped dataset's windows are physically sensible, say
why where they cannot be read, and survive their YAML form exactly (issue 25 item 1)."""

from __future__ import annotations

import functools
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from kroco_ros.core.geometry import axis_angle_quat, quat_mul, rotate
from kroco_ros.core.instances import (
    NEEDS,
    InstanceFileError,
    SkillInstance,
    extract,
    from_yaml_dict,
    read_instances,
    to_yaml_dict,
    write_instances,
)
from kroco_ros.core.recognition.dataset import read_dataset
from kroco_ros.core.samples import GRASP_UNKNOWN, Samples, resample

SHIPPED = Path(__file__).resolve().parents[2] / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'


@functools.cache
def _dataset():
    return read_dataset(SHIPPED)


@functools.cache
def _entries(skill: str, environment: str | None = None, n: int = 6):
    ds = _dataset()
    its = [
        it
        for it in ds.interactions
        if it.skill == skill and (environment is None or it.environment == environment)
    ]
    return its[:n]


def _instances(skill, environment=None, n=6):
    return [
        (it, extract(it.samples, it.skill, int(it.key))) for it in _entries(skill, environment, n)
    ]


def test_a_press_on_a_table_points_up_and_holds_the_planned_level():
    for it, inst in _instances('press', 'table'):
        assert not inst.unknown, inst.unknown
        assert inst.contact_normal[2] > 0.95  # the table pushes the robot up
        assert inst.force == pytest.approx(it.attrs['target_force'], rel=0.15)
        assert 0.25 <= inst.hold_s <= inst.duration_s
        # Not needed by a press: NaN, and not called unknown.
        assert math.isnan(inst.angle) and 'angle' not in inst.unknown
        assert inst.time_limit_s > inst.duration_s


def test_a_slide_moves_across_its_normal_and_its_path_lies_in_the_surface():
    for _, inst in _instances('press_and_slide', n=4):
        assert not inst.unknown, inst.unknown
        assert abs(inst.motion_direction @ inst.contact_normal) < 0.1
        assert inst.distance > 0.05
        assert 2 <= len(inst.path) <= 200 and len(inst.path_t) == len(inst.path)
        assert np.allclose(inst.path[0], 0.0)
        # Task z is the normal: the path lies in the surface (its depth a tenth of its
        # extent at most, the tool's give and the hand's wobble).
        extent = np.ptp(inst.path[:, :2], axis=0).max()
        assert np.abs(inst.path[:, 2]).max() < 0.1 * extent
        assert np.all(np.diff(inst.path_t) > 0)


def test_a_turn_turns_by_a_real_angle_against_the_friction():
    for it, inst in _instances('turn', 'valve', n=4):
        assert not inst.unknown, inst.unknown
        assert abs(inst.rotation_axis[2]) > 0.9  # a tap turns about its vertical spindle
        assert inst.angle > 0.3
        assert inst.torque == pytest.approx(it.attrs['friction_torque'], rel=0.25)


def test_a_crank_turn_is_read_from_the_circle_the_hand_goes_round():
    for _, inst in _instances('turn', 'crank', n=3):
        assert not inst.unknown, inst.unknown
        assert inst.angle > 3.0  # half a turn or more, beyond one orientation's pi


def test_an_insert_goes_in_against_the_contact_force():
    for _, inst in _instances('insert', 'peg_hole', n=4):
        assert inst.motion_direction @ inst.contact_normal < -0.7
        assert 0.005 < inst.distance < 0.1


def test_a_push_moves_the_object_and_the_object_pushes_back():
    for _, inst in _instances('push', n=4):
        assert not inst.unknown, inst.unknown
        assert inst.contact_normal @ inst.motion_direction < -0.5
        assert inst.distance > 0.03
        assert abs(inst.motion_direction[2]) < 0.3  # over the table


def test_a_hand_over_pull_points_where_the_person_pulled():
    for it, inst in _instances('hand_over', n=4):
        f = it.samples.force
        big = np.linalg.norm(f, axis=1) > 3.0
        assert inst.motion_direction @ (f[big].mean(axis=0)) > 0
        assert inst.threshold > 1.5


def test_a_too_short_window_says_so_for_everything_it_needs():
    w = _entries('press')[0].samples.slice(0, 3)
    inst = extract(w, 'press')
    assert set(inst.unknown) == set(NEEDS['press'])
    assert all('too short' in why for why in inst.unknown.values())
    assert math.isnan(inst.force) and not inst.contact_normal.any()


def test_a_window_without_rotation_has_no_turn():
    # A press read as a turn: the hand never turned (its search slide, then the hold,
    # is no arc round a crank's axis either).
    for it in _entries('press', n=6):
        inst = extract(it.samples, 'turn')
        assert {'rotation_axis', 'angle', 'torque'} <= set(inst.unknown)
        assert 'rotation' in inst.unknown['angle'] and not inst.rotation_axis.any()


def test_a_hand_over_without_gripper_data_has_no_release_threshold():
    w = _entries('hand_over')[0].samples
    blind = replace(
        w,
        gripper_width=np.full(len(w), np.nan),
        grasp_status=np.full(len(w), GRASP_UNKNOWN, np.int8),
    )
    inst = extract(blind, 'hand_over')
    assert 'gripper' in inst.unknown['threshold'] and math.isnan(inst.threshold)
    assert 'motion_direction' not in inst.unknown
    assert inst.grasp_start == GRASP_UNKNOWN


def test_a_turned_base_frame_turns_the_vectors_and_nothing_else():
    w = _entries('press_and_slide')[0].samples
    q = axis_angle_quat([0.0, 0.0, 1.0], 1.0)
    turned = replace(
        w,
        position=rotate(q, w.position),
        orientation=quat_mul(q, w.orientation),
        force=rotate(q, w.force),
        torque=rotate(q, w.torque),
    )
    a, b = extract(w, 'press_and_slide'), extract(turned, 'press_and_slide')
    assert b.force == pytest.approx(a.force, rel=1e-9)
    assert b.distance == pytest.approx(a.distance, rel=1e-9)
    assert np.allclose(b.contact_normal, rotate(q, a.contact_normal), atol=1e-9)
    assert np.allclose(b.motion_direction, rotate(q, a.motion_direction), atol=1e-9)
    assert np.allclose(b.path, a.path, atol=1e-9)  # the task frame turned with it


def test_a_1khz_window_reads_as_its_50hz_one():
    w = _entries('press', 'table')[1].samples
    t = np.arange(0.0, w.duration, 1e-3)
    fast = Samples(
        t,
        *(
            np.column_stack([np.interp(t, w.t, c) for c in x.T])
            for x in (w.position, w.orientation, w.force, w.torque)
        ),
        np.interp(t, w.t, w.gripper_width),
        np.full(len(t), w.grasp_status[0], np.int8),
    )
    rng = np.random.default_rng(0)
    fast = replace(fast, force=fast.force + rng.normal(0.0, 0.3, fast.force.shape))
    a, b = extract(w, 'press'), extract(fast, 'press')
    assert b.force == pytest.approx(a.force, rel=0.03)
    assert b.hold_s == pytest.approx(a.hold_s, abs=0.3)
    assert resample(fast, 50.0).t[-1] == pytest.approx(w.t[-1], abs=0.02)


def _some() -> list[SkillInstance]:
    out = [extract(it.samples, it.skill, int(it.key)) for s in NEEDS for it in _entries(s, n=1)]
    return out + [extract(_entries('press')[0].samples.slice(0, 3), 'press', 99)]


def test_yaml_round_trip_is_exact_nan_included(tmp_path):
    insts = _some()
    assert any(math.isnan(i.hold_s) for i in insts) and any(i.unknown for i in insts)
    for i in insts:
        assert from_yaml_dict(to_yaml_dict(i)) == i
    path = tmp_path / 'instances.yaml'
    write_instances(path, insts)
    assert '.nan' in path.read_text() and 'position: [' in path.read_text()
    assert read_instances(path) == insts
    assert list(tmp_path.iterdir()) == [path]  # nothing left beside it


def test_equality_sees_a_changed_value():
    a = _some()[1]
    assert a != replace(a, force=a.force + 1e-12)
    assert a != replace(a, unknown={'force': 'x'})


@pytest.mark.parametrize(
    ('text', 'says'),
    [
        ('{a: 1}', 'not a list'),
        ('- {skill: press}', 'missing window_id'),
        ('- {window_id: 1, skill: fly}', 'unknown skill'),
        ('- {window_id: 1, skill: press, force: strong}', 'force must be a number'),
        ('- {window_id: 1, skill: press, contact_normal: [0, 1]}', 'list of 3 numbers'),
        ('- {window_id: 1, skill: press, colour: red}', 'unknown keys colour'),
        ('- {window_id: 1, skill: press, unknown: {size: big}}', 'unknown must map'),
        ('- [unclosed', 'not valid YAML'),
    ],
)
def test_a_bad_instance_file_is_refused_in_one_line(tmp_path, text, says):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(InstanceFileError, match=says) as e:
        read_instances(path)
    assert isinstance(e.value, ValueError) and '\n' not in str(e.value)


def test_a_missing_file_is_refused():
    with pytest.raises(InstanceFileError, match='no such file'):
        read_instances('/nonexistent/instances.yaml')
