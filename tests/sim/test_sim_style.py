"""Teaching styles, mounting and the added environments of the simulated teacher
(issue 8, item 1), checked physically on short runs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip('pybullet')

from kroco_ros.core.geometry import quat_to_matrix
from kroco_ros.core.recognition.segmentation import segment_indices
from kroco_ros.sim.teaching import Demonstration, families
from kroco_ros.sim.teaching.generate import DemoSpec, simulate_one
from kroco_ros.sim.teaching.motion import CONTACT
from kroco_ros.sim.teaching.scenes import load_scenes
from kroco_ros.sim.teaching.style import Style

RATE = 100.0
NOMINAL = Style.nominal()


def run(skill, seed, clean=True, sensor_offset=None, **kw):
    # The plain teacher unless a test asks for a family (sim/teaching/families.py; the
    # families are checked by test_sim_families.py).
    kw.setdefault('families_given', families.plain(skill))
    d = Demonstration(skill, seed, rate_hz=RATE, **kw)
    if clean:
        d.force_bias[:] = 0.0
        d.torque_bias[:] = 0.0
        d.force_noise = d.torque_noise = 0.0
    if sensor_offset is not None:
        d.robot.sensor_offset = sensor_offset
    samples, phases = [], []
    try:
        while not d.finished:
            samples.append(d.step())
            phases.append(d.plan.phase_at(d.k / RATE)[0])
    finally:
        d.close()
    x = {
        f: np.array([getattr(s, f) for s in samples])
        for f in ('t', 'position', 'orientation', 'force', 'torque')
    }
    x['phase'] = np.array(phases)
    return d, x


def _one_window(x):
    return len(segment_indices(x['t'], x['force'], x['torque'])) == 1


def test_every_entry_carries_its_style_and_mounting():
    cfg = load_scenes()
    for skill, k in (('press', 0), ('hand_over', 1)):
        a = simulate_one(DemoSpec(0, skill, k, 3)).attrs
        lo, hi = cfg['styles']['speed']
        assert lo <= a['speed'] <= hi
        assert a['hesitation'] in ('none', 'pause', 'slow')
        f_lo, f_hi = cfg['styles']['skills'][skill]['force']
        assert f_lo <= a['force_scale'] <= f_hi
        for key in ('base_height', 'sensor_offset'):
            lo, hi = cfg['mounting'][key]
            assert lo <= a[key] <= hi
        assert 0.1 < a['tcp_offset'] < 0.27


def test_pace_scales_the_slide_and_friction_still_matches():
    slow = dataclasses.replace(NOMINAL, speed=0.6)
    fast = dataclasses.replace(NOMINAL, speed=1.8)
    speeds = []
    for style in (slow, fast):
        _, x = run('press_and_slide', 5, tool='cylinder', environment='surface_wood', style=style)
        v = np.gradient(x['position'], axis=0) * RATE
        sliding = (np.linalg.norm(v[:, :2], axis=1) > 0.005) & (x['force'][:, 2] > 2.0)
        speeds.append(np.percentile(np.linalg.norm(v[sliding, :2], axis=1), 90))
        f = x['force'][sliding & (np.linalg.norm(v[:, :2], axis=1) > 0.02)]
        ratio = np.linalg.norm(f[:, :2], axis=1) / f[:, 2]
        assert abs(np.median(ratio) - 0.45) < 0.05 * 0.45, np.median(ratio)
        assert _one_window(x)
    # The same plan, three times the pace: the slide about three times as fast.
    assert 2.4 < speeds[1] / speeds[0] < 3.6, speeds


def test_dwell_lengthens_the_press_and_force_scale_sets_its_level():
    d1, x1 = run('press', 11, tool='bar', environment='table', style=NOMINAL)
    long = dataclasses.replace(NOMINAL, dwell=2.0, force_scale=1.4)
    d2, x2 = run('press', 11, tool='bar', environment='table', style=long)
    assert d2.plan.info['force'] == pytest.approx(1.4 * d1.plan.info['force'])
    hold = d1.plan.phases[3]
    assert hold.kind == CONTACT and hold.still
    a1, a2 = d1.annotation(), d2.annotation()
    # Only the hold (and nothing else) is twice as long.
    assert (a2.end - a2.start) - (a1.end - a1.start) == pytest.approx(hold.duration, abs=0.05)
    for d, x in ((d1, x1), (d2, x2)):
        fz = x['force'][x['phase'] == 3, 2]
        target = d.plan.info['force']
        assert np.all(np.abs(fz - target) < 0.05 * target), (fz.min(), fz.max(), target)


def test_a_pause_stands_still_in_contact_and_keeps_one_window():
    base = Demonstration(
        'press_and_slide', 7, rate_hz=RATE, style=NOMINAL, environment='surface_steel'
    )
    slide = next(
        i for i, p in enumerate(base.plan.phases) if p.kind == CONTACT and not p.still and i > 2
    )
    base.close()
    pause = dataclasses.replace(
        NOMINAL,
        hesitation='pause',
        hesitation_at=0.5,
        hesitation_depth=0.5,
        hesitation_width=0.1,
        hesitation_phase=slide,
    )
    d, x = run('press_and_slide', 7, style=pause, environment='surface_steel', clean=False)
    v = np.linalg.norm(np.gradient(x['position'], axis=0) * RATE, axis=1)
    in_slide = x['phase'] == slide
    # The hand stands still for about the pause, mid-slide, still pressing.
    still = in_slide & (v < 0.003)
    assert 0.4 <= still.sum() / RATE <= 0.8, still.sum() / RATE
    assert np.all(x['force'][still, 2] > 3.0)
    assert _one_window(x)
    assert d.plan.duration == pytest.approx(
        Demonstration(
            'press_and_slide', 7, style=NOMINAL, environment='surface_steel'
        ).plan.duration
        + 0.5
        + 0.1,
        abs=0.3,
    )


def test_the_moments_are_about_the_mounted_sensor():
    # The same physics measured about two points 5 cm apart along the hand's axis:
    # m' = m + (p - p') x f (here p - p' = 0.05 z_hand).
    kw = dict(tool='bar', environment='box_edges', style=NOMINAL)
    _, a = run('contour', 3, sensor_offset=0.0, **kw)
    _, b = run('contour', 3, sensor_offset=-0.05, **kw)
    assert np.array_equal(a['force'], b['force'])
    z = np.array([quat_to_matrix(q)[:, 2] for q in a['orientation']])
    expected = a['torque'] + np.cross(0.05 * z, a['force'])
    assert np.allclose(b['torque'], expected, atol=1e-9)
    assert np.abs(b['torque'] - a['torque']).max() > 0.1  # a sideways contour force


def test_base_height_moves_the_table_in_the_base_frame():
    d, x = run('press', 2, environment='table', tool='cylinder', style=NOMINAL)
    h = d.mounting['base_height']
    hold = x['phase'] == 3
    # The tool tip rests on the table top, h below the base (its centre up to r sin 30 deg
    # higher when the cylinder leans).
    z = x['position'][hold, 2] + h
    assert np.all((z > -0.002) & (z < 0.0125 * 0.5 + 0.002)), (z.min(), z.max(), h)


def test_grasp_shift_moves_the_tool_centre_point():
    offsets = {
        round(Demonstration('touch', s, tool='bar', style=NOMINAL).mounting['tcp_offset'], 3)
        for s in range(6)
    }
    assert len(offsets) >= 3
    assert all(0.245 - 0.0125 <= o <= 0.245 + 0.0125 for o in offsets), offsets


def test_press_on_the_foam_pad_sinks_in():
    d, x = run('press', 4, environment='foam_pad', tool='cylinder', style=NOMINAL)
    hold = x['phase'] == 3
    target = d.plan.info['force']
    fz = x['force'][hold, 2]
    # On the soft pad the hand's tremor makes the force wobble more than on a rigid
    # surface (and a leaning tool's rim meeting the foam gives single-sample jolts); on
    # average it is the teacher's.
    assert abs(np.median(fz) - target) < 0.03 * target, (np.median(fz), target)
    assert np.percentile(np.abs(fz - target), 95) < 0.1 * target, (fz.min(), fz.max(), target)
    env = d.scene.env
    onset = np.flatnonzero(np.linalg.norm(x['force'], axis=1) > 0.5)[0]
    sink = x['position'][onset, 2] - x['position'][hold, 2].mean()
    # The pad gives on the order of F / k (Bullet applies k per contact point, so a tool
    # resting on two or more points sinks less).
    give = target / env.params['stiffness']
    assert 0.4 * give < sink < 1.5 * give and sink > 0.001, (sink, give)
    assert _one_window(x)


def test_contour_round_the_post_presses_toward_its_axis():
    d, x = run('contour', 6, environment='round_post', tool='cylinder', style=NOMINAL)
    env = d.scene.env
    path = x['phase'] == 4  # approach x3, onto the surface, the path
    assert path.sum() > 30
    f = x['force'][path]
    centre = d.robot.point_to_base(env.centre)
    radial = x['position'][path, :2] - centre[:2]
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    fh = f[:, :2] / np.linalg.norm(f[:, :2], axis=1, keepdims=True)
    # The post pushes the tool outward, away from its axis (plus some friction).
    assert np.median(np.sum(fh * radial, axis=1)) > 0.9
    target = d.plan.info['force']
    assert abs(np.median(np.linalg.norm(f[:, :2], axis=1)) - target) < 0.3 * target
    assert _one_window(x)


@pytest.mark.parametrize('shape', ['corner', 'zigzag'])
def test_slide_paths_follow_the_table_axes(shape, monkeypatch):
    from kroco_ros.sim.teaching.teacher import press_and_slide

    monkeypatch.setattr(press_and_slide, 'PATH_SHAPES', (shape,))
    d, x = run('press_and_slide', 2, environment='surface_rubber', style=NOMINAL, clean=False)
    assert d.plan.info['path_shape'] == shape
    assert _one_window(x)
    # Slides stay on the table's axes (docs/simulation.md: friction): in the world frame every
    # sliding step is along x or along y.
    R = d.robot.R_base
    v = np.gradient(x['position'], axis=0) @ R.T * RATE
    moving = (np.linalg.norm(v[:, :2], axis=1) > 0.02) & (x['force'][:, 2] > 2.0)
    assert moving.sum() > 20
    along = np.abs(v[moving, :2]).max(axis=1) / np.linalg.norm(v[moving, :2], axis=1)
    assert np.median(along) > 0.97
    assert (np.abs(v[moving, 0]) > np.abs(v[moving, 1])).any()
    assert (np.abs(v[moving, 1]) > np.abs(v[moving, 0])).any()
