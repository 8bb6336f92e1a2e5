"""Conditioning on the simulator: a sensor that feels a heavy tool, a held object, a bias
fixed to the sensor (pose-dependent in the base frame) and more white noise gives, once
compensated with a payload identified from still poses, the windows and labels of the
clean stream, touches included."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from kroco_ros.bags.offline import same_windows
from kroco_ros.core.conditioning import (
    Conditioner,
    ConditioningParams,
    identify_payload,
    merge_still_blocks,
    still_blocks,
)
from kroco_ros.core.recognition.model import SkillModel, default_model_path
from kroco_ros.core.recognition.segmentation import SegmentationParams
from kroco_ros.core.recognition.stream import StreamSegmenter
from kroco_ros.core.samples import Samples
from kroco_ros.core.skills import SKILLS
from kroco_ros.sim.teaching import families
from kroco_ros.sim.teaching.sensor import WristLoad, still_poses
from kroco_ros.sim.teaching.session import Demonstration
from kroco_ros.sim.tools import load_tools
from kroco_ros.sim.world import GRAVITY

# One worker for the whole module (pytest.ini): both cutoffs of the loaded-stream test
# share _run_cached's eight demonstrations.
pytestmark = pytest.mark.xdist_group('conditioning_sim')

RATE = 250.0
BIAS = dict(force_bias=(0.5, -0.3, 0.4), torque_bias=(0.03, -0.02, 0.01))
NOISE = dict(
    force_noise=0.06, torque_noise=0.003
)  # a strain-gauge wrist sensor (docs/simulation.md)
# The bar made heavy (0.8 kg more, 15 cm out), the cylinder as a held object, the bare
# gripper with its hand: what each demonstration's sensor carries.
LOADS = {
    'bar': WristLoad(extra_mass=0.8, extra_com=(0.0, 0.0, 0.15), **BIAS, **NOISE),
    'cylinder': WristLoad(**BIAS, **NOISE),
    'gripper': WristLoad(**BIAS, **NOISE),
}
TOOL = {'turn': 'gripper', 'push': 'gripper', 'touch': 'gripper', 'insert': 'cylinder'}


@functools.cache
def _payload(tool: str):
    s = still_poses(load_tools()[tool], LOADS[tool], rate_hz=RATE)
    blocks = merge_still_blocks(still_blocks(s['t'], s['force'], s['torque'], s['orientation']))
    return identify_payload(
        [b.orientation for b in blocks],
        [b.force for b in blocks],
        [b.torque for b in blocks],
        gravity=(0.0, 0.0, -GRAVITY),
    )


def _run(skill: str, tool: str):
    """One demonstration: its samples (clean) and the load its sensor feels on top. The
    plain teacher: the payload is identified from poses within 35 deg of gripper-down
    (`still_poses`), and a heavy bar held sideways at a wall (the surface family) lies
    outside them (compensated, it stays above 2 N there)."""
    d = Demonstration(
        skill,
        (7, SKILLS.index(skill)),
        rate_hz=RATE,
        tool=tool,
        families_given=families.plain(skill),
    )
    load, rng = LOADS[tool], LOADS[tool].rng(0)
    clean, extra = [], []
    try:
        while not d.finished:
            clean.append(d.step())
            extra.append(load.wrench(d.robot, rng))
    finally:
        d.close()
    return clean, extra


def _windows(samples, forces, torques, conditioner=None):
    seg = StreamSegmenter(SegmentationParams(), conditioner=conditioner)
    return seg.segment(Samples.of(samples), forces, torques)


def test_the_load_option_adds_exactly_what_the_sensor_model_gives():
    load = LOADS['bar']
    a = Demonstration('press', (7, 1), rate_hz=RATE, tool='bar', load=load)
    b = Demonstration('press', (7, 1), rate_hz=RATE, tool='bar')
    rng = load.rng(0)
    try:
        for _ in range(50):
            sa, sb = a.step(), b.step()
            lf, lm = load.wrench(b.robot, rng)
            np.testing.assert_allclose(sa.force, sb.force + lf, atol=1e-12)
            np.testing.assert_allclose(sa.torque, sb.torque + lm, atol=1e-12)
    finally:
        a.close()
        b.close()


def test_payload_identified_on_still_poses_matches_the_model():
    p = _payload('bar')
    d = Demonstration('press', (7, 1), rate_hz=RATE, tool='bar')
    try:
        r = d.robot
        links = [8, 9, 10, 12]
        mass = sum(r.c.getDynamicsInfo(r.id, k)[0] for k in links) + 0.8
    finally:
        d.close()
    assert p.mass == pytest.approx(mass, abs=0.02)
    np.testing.assert_allclose(p.force_bias, BIAS['force_bias'], atol=0.05)
    np.testing.assert_allclose(p.torque_bias, BIAS['torque_bias'], atol=0.01)
    assert p.poses >= 4


@pytest.fixture(scope='module')
def model():
    return SkillModel.load(default_model_path())


@pytest.mark.parametrize('cutoff_hz', [0.0, 30.0])
def test_compensated_loaded_stream_gives_the_clean_windows_and_labels(model, cutoff_hz):
    mismatches = []
    for skill in SKILLS:
        tool = TOOL.get(skill, 'bar')
        clean, extra = _run_cached(skill, tool)
        f0 = [s.force for s in clean]
        m0 = [s.torque for s in clean]
        loaded_f = [s.force + e[0] for s, e in zip(clean, extra)]
        loaded_m = [s.torque + e[1] for s, e in zip(clean, extra)]
        ref = _windows(clean, f0, m0)
        assert ref, f'{skill}: no window on the clean stream'
        labels = [model.label(w).skill for w in ref]
        if cutoff_hz:
            # A low-pass filter moves window edges (it smooths a brief spike at the onset
            # away): compare with the clean stream through the same filter, and the labels
            # with the unfiltered clean ones.
            only_filter = ConditioningParams(cutoff_hz=cutoff_hz, rate_hz=RATE)
            ref = _windows(clean, f0, m0, Conditioner(only_filter))
        # Uncompensated, the weight alone holds the sensor above 2 N: one endless contact.
        raw = _windows(clean, loaded_f, loaded_m)
        assert len(raw) <= 1 and raw[0].duration > 0.9 * clean[-1].t - clean[0].t - 1.0
        cond = Conditioner(
            ConditioningParams(cutoff_hz=cutoff_hz, rate_hz=RATE, payload=_payload(tool))
        )
        got = _windows(clean, loaded_f, loaded_m, cond)
        ok, why = same_windows(
            [(w.t[0], w.t[-1]) for w in ref], [(w.t[0], w.t[-1]) for w in got], 6 / RATE
        )
        if not ok:
            mismatches.append(f'{skill}: {why}')
            continue
        for la, b in zip(labels, got):
            lb = model.label(b).skill
            if la != lb:
                mismatches.append(f'{skill}: label {lb} against {la} on the clean stream')
    assert not mismatches, mismatches


@functools.cache
def _run_cached(skill, tool):
    return _run(skill, tool)
