"""Physical plausibility of the simulated teaching (issue 3, item 9), on short runs.

The sensor's bias and noise are switched off here, so each check sees the contact
physics itself; segmentation is checked with them on.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('pybullet')

from kroco_ros.core.recognition.segmentation import segment_indices
from kroco_ros.core.samples import SAMPLE_FIELDS
from kroco_ros.core.skills import SKILLS
from kroco_ros.sim.teaching import Demonstration, families
from kroco_ros.sim.teaching.motion import CONTACT
from support.sim_checks import one_window

RATE = 100.0


def run(skill, seed, clean=True, **kw):
    """Samples of one demonstration, with the plan phase of each, and the demonstration."""
    # The plain teacher unless a test asks for a family (sim/teaching/families.py; the
    # families are checked by test_sim_families.py).
    kw.setdefault('families_given', families.plain(skill))
    d = Demonstration(skill, seed, rate_hz=RATE, **kw)
    if clean:
        d.force_bias[:] = 0.0
        d.torque_bias[:] = 0.0
        d.force_noise = d.torque_noise = 0.0
    samples, phases, extra = [], [], []
    try:
        while not d.finished:
            samples.append(d.step())
            phases.append(d.plan.phase_at(d.k / RATE)[0])
            extra.append(_probe(d))
    finally:
        d.close()
    x = {f: np.array([getattr(s, f) for s in samples]) for f in SAMPLE_FIELDS}
    x['phase'] = np.array(phases)
    x['probe'] = extra
    return d, x


def _probe(d):
    """State of the environment's loose parts (box position, valve angle)."""
    env = d.scene.env
    c = d.client
    if 'box' in env.bodies and env.kind in ('loose_box', 'loose_object'):
        return np.array(c.getBasePositionAndOrientation(env.bodies['box'])[0])
    if 'valve' in env.bodies:
        return c.getJointState(env.bodies['valve'], 0)[:2]
    if 'rail_friction' in env.params:
        return c.getJointState(env.bodies['hole'], 0)[:2]
    return None


def _phase_kinds(d):
    return [p.kind for p in d.plan.phases]


def test_press_holds_its_target_force():
    d, x = run('press', 11, tool='bar', environment='table')
    target = d.plan.info['force']
    hold = x['phase'] == 3  # approach, descend, ramp, hold
    assert _phase_kinds(d)[3] == CONTACT and hold.sum() > 50
    fz = x['force'][hold, 2]
    # The table pushes the robot up with the force the teacher presses down with.
    assert np.all(np.abs(fz - target) < 0.05 * target), (fz.min(), fz.max(), target)
    # Sideways only what static friction takes up of the hand's unsteadiness.
    assert np.all(np.linalg.norm(x['force'][hold, :2], axis=1) < 0.2 * target)


@pytest.mark.parametrize('env', ['surface_ptfe', 'surface_wood', 'surface_rubber'])
def test_sliding_friction_matches_the_surface(env):
    d, x = run('press_and_slide', 5, tool='cylinder', environment=env)
    mu = d.scene.env.params['friction']
    v = np.gradient(x['position'], axis=0) * RATE
    sliding = (np.linalg.norm(v[:, :2], axis=1) > 0.02) & (x['force'][:, 2] > 2.0)
    assert sliding.sum() > 20
    f = x['force'][sliding]
    ratio = np.linalg.norm(f[:, :2], axis=1) / f[:, 2]
    assert abs(np.median(ratio) - mu) < 0.05 * max(mu, 0.3), (np.median(ratio), mu)
    # Friction on the robot opposes its motion (the sign trap of getContactPoints).
    vs = v[sliding, :2]
    cos = (
        np.sum(f[:, :2] * vs, axis=1)
        / np.linalg.norm(f[:, :2], axis=1)
        / np.linalg.norm(vs, axis=1)
    )
    assert np.median(cos) < -0.95


def test_touch_stays_light():
    for seed in (1, 2, 3):
        _, x = run('touch', seed, clean=False)
        fn = np.linalg.norm(x['force'], axis=1)
        windows = segment_indices(x['t'], x['force'], x['torque'])
        assert len(windows) == 1
        a, b = windows[0]
        assert 2.5 < np.median(fn[a:b]) < 6.0
        assert fn.max() < 12.0
        assert x['t'][b - 1] - x['t'][a] < 1.5


def test_valve_moment_plateau_matches_its_friction():
    d, x = run('turn', 4, environment='valve')
    friction = d.scene.env.params['friction_torque']
    turning = x['phase'] == 3  # approach, descend, close, turn
    mz = x['torque'][turning, 2]
    plateau = np.abs(mz[len(mz) // 3 : 2 * len(mz) // 3])
    assert abs(np.median(plateau) - friction) < 0.1 * friction, (np.median(plateau), friction)
    # The valve did turn, by about what the teacher asked.
    angles = [p[0] for p in x['probe']]
    turned = abs(angles[-1] - angles[0])
    assert turned > 0.6 * abs(d.plan.info['angle'])
    # Holding throughout the turn (a hand that shakes more can make the fingers settle on
    # the handle up to 0.1 s into it: the plan does not wait for the gripper's report).
    held = turning & (x['t'] > x['t'][turning][0] + 0.1)
    assert set(x['grasp_status'][held]) == {1}


def test_peg_reaches_the_bottom_of_the_hole():
    for tool in ('cylinder', 'bar'):
        d, x = run('insert', 2, tool=tool)
        bottom = d.scene.env.params['bottom'] - d.mounting['base_height']  # base frame
        assert abs(x['position'][:, 2].min() - bottom) < 0.002, tool
        assert set(x['grasp_status']) == {1}


def test_pushed_box_moves_while_the_gripper_is_open():
    d, x = run('push', 6, tool='gripper', environment='loose_box')
    boxes = np.array(x['probe'])
    moved = boxes[-1] - boxes[0]
    u = d.plan.info['push_dir']
    assert moved @ u > 0.5 * d.plan.info['distance'], (moved, u)
    assert np.linalg.norm(moved - (moved @ u) * u) < 0.4 * (moved @ u)  # mostly along u
    pushing = np.linalg.norm(x['force'], axis=1) > 2.0
    assert pushing.sum() > 20
    assert np.all(x['gripper_width'][pushing] < 0.05)  # open
    assert set(x['grasp_status']) == {-1}


def test_hand_over_shows_the_pull_while_the_tool_is_held():
    d, x = run('hand_over', 8, tool='bar')
    t0, t1 = (d.plan.real_time(v) for v in d.plan.info['pull_hold'])  # plan -> real time
    t = x['t']
    held = (t > t0 + 0.05) & (t < t1 - 0.05)
    assert held.sum() > 20
    expected = d.plan.info['force'] * d.robot.to_base(d.plan.info['pull_dir'])
    assert np.allclose(x['force'][held], expected, atol=0.05)
    assert set(x['grasp_status'][held]) == {1}
    assert np.abs(x['torque'][held]).max() > 0.3  # pulled 25 cm below the wrist


def test_same_seed_same_data():
    _, a = run('press_and_slide', 9, clean=False)
    _, b = run('press_and_slide', 9, clean=False)
    for f in ('position', 'force', 'torque', 'gripper_width', 'grasp_status'):
        assert np.array_equal(a[f], b[f]), f
    _, c = run('press_and_slide', 10, clean=False)
    assert len(c['t']) != len(a['t']) or not np.array_equal(a['force'], c['force'])


@pytest.mark.parametrize('skill', SKILLS)
def test_each_skill_segments_into_one_contact_window(skill):
    d, x = run(skill, 21, clean=False)
    windows = segment_indices(x['t'], x['force'], x['torque'])
    assert len(windows) == 1, [(x['t'][a], x['t'][b - 1]) for a, b in windows]
    a, b = windows[0]
    ann = d.annotation()
    # The window is the contact interaction: it lies within the teacher's ground truth
    # and covers most of it; free motion stays below both thresholds.
    assert ann.start - 0.02 <= x['t'][a] and x['t'][b - 1] <= ann.end + 0.02
    assert (x['t'][b - 1] - x['t'][a]) > 0.6 * (ann.end - ann.start)
    free = (x['t'] < ann.start) | (x['t'] > ann.end)
    assert np.linalg.norm(x['force'][free], axis=1).max() < 1.5
    assert np.linalg.norm(x['torque'][free], axis=1).max() < 0.1


# ------------------------------------------------------------------------------------
# The environments added for breadth (issue 8): insert, turn, push and hand-over each in
# several physically different scenes. One clean run per scene checks its physics; the
# sensor's bias and noise are then added as the simulator adds them (they never feed
# back into the physics: the controller does not read the sensor) to check that the
# demonstration segments into exactly one contact window inside the ground truth.


def _one_window(d, x, seed):
    return one_window(d, x, seed)


@pytest.mark.parametrize(
    ('env', 'tool'), [('round_hole', 'cylinder'), ('round_hole', 'bar'), ('socket', 'plug')]
)
def test_peg_reaches_the_bottom_of_other_holes(env, tool):
    d, x = run('insert', 3, tool=tool, environment=env)
    bottom = d.scene.env.params['bottom'] - d.mounting['base_height']  # base frame
    assert abs(x['position'][:, 2].min() - bottom) < 0.002
    assert set(x['grasp_status']) == {1}
    _one_window(d, x, 3)


def test_part_on_a_rail_gives_way_under_the_peg():
    from kroco_ros.sim.teaching.style import Style

    # At the nominal pace: a fast teacher also accelerates the part, on top of its friction.
    d, x = run('insert', 4, tool='cylinder', environment='sliding_part', style=Style.nominal())
    p = d.scene.env.params
    bottom = p['bottom'] - d.mounting['base_height']  # base frame
    assert abs(x['position'][:, 2].min() - bottom) < 0.002
    slid = np.array([q[0] for q in x['probe']])
    assert abs(slid[-1] - slid[0]) > 0.001  # the part moved along its rail
    # Sliding in, the wall pushes back with about the rail's friction (the part gives way).
    descent = x['phase'] == 3  # approach, land, slide over, down the hole
    lateral = np.linalg.norm(x['force'][descent, :2], axis=1)
    mid = lateral[len(lateral) // 4 : 3 * len(lateral) // 4]
    assert abs(np.median(mid) - p['rail_friction']) < 0.25 * p['rail_friction']
    _one_window(d, x, 4)


@pytest.mark.parametrize('env', ['knob', 'bottle_cap'])
def test_round_heads_turn_against_their_friction(env):
    d, x = run('turn', 5, environment=env)
    friction = d.scene.env.params['friction_torque']
    turning = x['phase'] == 3  # approach, descend, close, turn
    mz = x['torque'][turning, 2]
    plateau = np.abs(mz[len(mz) // 3 : 2 * len(mz) // 3])
    assert abs(np.median(plateau) - friction) < 0.15 * friction, (np.median(plateau), friction)
    angles = [q[0] for q in x['probe']]
    assert abs(angles[-1] - angles[0]) > 0.6 * abs(d.plan.info['angle'])
    # The teacher turns as the fingers close: holding from the first third on.
    status = x['grasp_status'][turning]
    assert set(status[len(status) // 3 :]) == {1}
    _one_window(d, x, 5)


@pytest.mark.parametrize('tool', ['cylinder', 'bar'])
def test_held_tools_turn_a_dial_about_their_own_axis(tool):
    # Turn with a held tool (issue 8: two tools per skill): the tool's axis on the dial's
    # spindle, pressed on its rubber face, the hand turned about that axis. Friction at the
    # tip carries the moment: the dial follows the hand, the tip slipping a little at
    # times (Bullet's flat-on-flat contact holds about 5 mNm per newton pressed), and the
    # wrist feels at least the dial's friction.
    d, x = run('turn', 6, tool=tool, environment='dial')
    friction = d.scene.env.params['friction_torque']
    turning = x['phase'] == 3  # approach, descend, lean on it, turn
    mz = np.abs(x['torque'][turning, 2])
    angles = [q[0] for q in x['probe']]
    turned, asked = abs(angles[-1] - angles[0]), abs(d.plan.info['angle'])
    assert 0.5 * asked < turned < 1.05 * asked, (turned, asked)
    assert np.median(mz[len(mz) // 3 :]) > 0.7 * friction
    # Pressed on the dial throughout the turn (it pushes the tool up).
    assert np.all(x['force'][turning, 2] > 1.0), x['force'][turning, 2].min()
    assert set(x['grasp_status']) == {1}
    _one_window(d, x, 6)


@pytest.mark.parametrize(('env', 'tool'), [('square_drive', 'bar'), ('slotted_screw', 'plug')])
def test_a_key_in_its_drive_turns_the_head_like_a_grasp(env, tool):
    # Turn with a held tool as the key (issue 8: a held-tool turn with a grasp's moment):
    # seated in the drive with a light push, the hand turned about the key's axis. The
    # head follows the hand, and the wrist feels the spindle's friction about the tool's
    # axis, opposing the turn (the torque limit of the spindle's friction motor, which
    # it applies while the head slides), with hardly any force.
    d, x = run('turn', 6, tool=tool, environment=env)
    p = d.scene.env.params
    turning = x['phase'] == 3  # approach, descend, seat it, turn
    angles = np.array([q[0] for q in x['probe']])
    turned, asked = angles[-1] - angles[0], d.plan.info['angle']
    assert 0.8 * abs(asked) < abs(turned) < 1.05 * abs(asked) and turned * asked > 0
    mz = x['torque'][turning, 2]
    plateau = mz[len(mz) // 3 : 2 * len(mz) // 3]
    # Opposing the turn (base frame z is the world's: the base only yaws).
    assert np.all(np.sign(plateau) == -np.sign(asked))
    assert abs(np.median(np.abs(plateau)) - p['friction_torque']) < 0.1 * p['friction_torque']
    assert np.median(np.linalg.norm(x['force'][turning], axis=1)) < 2.0 * p['press'][1]
    # Once it is let go, the drive holds nothing: the key comes out free.
    after = x['phase'] >= len(d.plan.phases) - 1
    assert np.all(np.abs(x['torque'][after, 2]) < 0.05)
    assert d.plan.coupling is not None and d.plan.coupling.cid is None
    assert set(x['grasp_status']) == {1}
    _one_window(d, x, 6)


@pytest.mark.parametrize(
    ('env', 'tool'),
    [
        ('heavy_box', 'gripper'),
        ('can', 'bar'),
        ('box_on_ptfe', 'bar'),
        ('box_on_rubber', 'gripper'),
    ],
)
def test_pushed_objects_slide_against_their_ground_friction(env, tool):
    d, x = run('push', 7, tool=tool, environment=env)
    p = d.scene.env.params
    u = d.plan.info['push_dir']
    moved = x['probe'][-1] - x['probe'][0]
    assert moved @ u > 0.5 * d.plan.info['distance'], (moved, u)
    assert np.linalg.norm(moved - (moved @ u) * u) < 0.4 * (moved @ u)
    # While it slides the pusher feels Coulomb friction, mu m g, against the push.
    pushing = x['phase'] == 3
    along = -(x['force'][pushing] @ d.robot.to_base(u))
    mid = along[len(along) // 3 : 2 * len(along) // 3]
    mu_m_g = p['friction'] * p['mass'] * 9.81
    assert abs(np.median(mid) - mu_m_g) < 0.2 * mu_m_g, (np.median(mid), mu_m_g)
    assert set(x['grasp_status']) == ({1} if d.tool.held else {-1})
    _one_window(d, x, 7)


def _twist(d, x, sel):
    # The moment about the held object's own axis (the hand's z): a hand-over never twists.
    from kroco_ros.core.geometry import quat_to_matrix

    z = np.array([quat_to_matrix(q)[:, 2] for q in x['orientation'][sel]])
    return np.abs(np.sum(x['torque'][sel] * z, axis=1))


@pytest.mark.parametrize(
    ('env', 'tool'),
    [('person_takes', 'bar'), ('person_gives', 'cylinder'), ('person_takes', 'gripper')],
)
def test_person_takes_or_gives_without_twisting(env, tool):
    d, x = run('hand_over', 9, tool=tool, environment=env)
    t0, t1 = (d.plan.real_time(v) for v in d.plan.info['pull_hold'])  # plan -> real time
    held = (x['t'] > t0 + 0.05) & (x['t'] < t1 - 0.05)
    assert held.sum() > 20
    expected = d.plan.info['force'] * d.robot.to_base(d.plan.info['pull_dir'])
    assert np.allclose(x['force'][held], expected, atol=0.05)
    assert _twist(d, x, held).max() < 0.02
    _one_window(d, x, 9)


@pytest.mark.parametrize('tool', ['cylinder', 'gripper'])
def test_a_palm_presses_the_held_object_by_contact(tool):
    d, x = run('hand_over', 10, tool=tool, environment='person_palm')
    t0, t1 = (d.plan.real_time(v) for v in d.plan.info['pull_hold'])  # plan -> real time
    held = (x['t'] > t0 + 0.1) & (x['t'] < t1 - 0.05)
    assert held.sum() > 20
    along = x['force'][held] @ d.robot.to_base(d.plan.info['pull_dir'])
    force = d.plan.info['force']
    assert np.all(np.abs(along - force) < 0.15 * force + 0.5), (along.min(), along.max(), force)
    # The push meets the object on its surface, so its line passes within the object's
    # section (for the bare gripper: its closed fingers, 2 cm each side): no more twist.
    half = {'cylinder': d.tool.radius}.get(d.tool.shape, 0.02)
    assert _twist(d, x, held).max() < half * force + 0.02
    # The teacher yields a little (small displacements): the tool moves with the push.
    before = x['t'] < d.plan.real_time(d.plan.info['pull_start'])
    shift = (x['position'][held][-1] - x['position'][before][-1]) @ d.robot.to_base(
        d.plan.info['pull_dir']
    )
    assert 0.0 < shift < 0.04
    _one_window(d, x, 10)
