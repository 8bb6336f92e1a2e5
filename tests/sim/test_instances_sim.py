"""Skill instances read from simulated demonstrations agree with the scripted teacher's
own plan (issue 25 item 1): the press level, the turn's axis and angle, the push's
direction and displacement, the insertion depth. The window is the one the segmenter
cuts from the noisy sensor stream (no free motion before the contact), as live."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from kroco_ros.core.instances import extract
from kroco_ros.core.recognition.segmentation import segment_indices
from kroco_ros.core.samples import SAMPLE_FIELDS, Samples
from kroco_ros.sim.teaching import Demonstration

pytestmark = pytest.mark.xdist_group('instances_sim')
RATE = 100.0


@functools.cache
def _demo(skill: str, seed: int, **kw):
    """(instance of the segmented window, plan info, robot base yaw) of one demonstration."""
    d = Demonstration(skill, (25, seed), rate_hz=RATE, lead=0.3, tail=0.3, **dict(kw))
    try:
        samples = []
        while not d.finished:
            samples.append(d.step())
        info, to_base = dict(d.plan.info), d.robot.to_base
        x = {f: np.array([getattr(s, f) for s in samples]) for f in SAMPLE_FIELDS}
    finally:
        d.close()
    windows = segment_indices(x['t'], x['force'], x['torque'])
    a, b = max(windows, key=lambda w: w[1] - w[0])
    w = Samples(*(x[f][a:b] for f in SAMPLE_FIELDS))
    return extract(w, skill), info, to_base


@pytest.mark.parametrize('seed', [1, 2])
def test_a_press_reads_the_level_the_teacher_pressed_with(seed):
    inst, info, _ = _demo('press', seed, environment='table')
    assert not inst.unknown, inst.unknown
    assert inst.force == pytest.approx(info['force'], rel=0.15)
    assert inst.contact_normal[2] > 0.9  # a table pushes up
    assert inst.hold_s > 0.25


def test_a_turn_reads_the_angle_the_teacher_turned_by():
    inst, info, _ = _demo('turn', 3, environment='valve', tool='gripper')
    assert not inst.unknown, inst.unknown
    # The valve turns about the vertical spindle by the planned angle (right-handed).
    signed = inst.angle * np.sign(inst.rotation_axis[2])
    assert abs(inst.rotation_axis[2]) > 0.95
    assert signed == pytest.approx(info['angle'], rel=0.10)
    assert inst.torque > 0.0


def test_a_push_reads_the_direction_and_the_displacement():
    inst, info, to_base = _demo('push', 4, environment='loose_box')
    assert not inst.unknown, inst.unknown
    assert inst.motion_direction @ to_base(info['push_dir']) > 0.95
    assert inst.distance == pytest.approx(info['distance'], abs=0.01)
    assert inst.contact_normal @ inst.motion_direction < -0.5  # the box pushes back


def test_an_insert_reads_its_axis_and_depth():
    inst, info, _ = _demo('insert', 5, environment='peg_hole')
    assert 'motion_direction' not in inst.unknown and 'distance' not in inst.unknown
    assert inst.motion_direction[2] < -0.9  # down into the hole
    assert inst.distance == pytest.approx(info['depth'], abs=0.01)
