"""Teaching-style families of h19-fam-b (issue 19 item 2): turning by a lever or a crank,
contours round a free-form outline, the peg let go in its hole. Each is drawn, stored in
the plan's info, and physically sane, on short runs (simulated from a little before the
contact: `lead`, to a little after it: `tail`).

The sensor's bias and noise are off for the physics checks and added, as the simulator
adds them, for the check that a demonstration segments into one contact window.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

pytest.importorskip('pybullet')

from kroco_ros.core.geometry import quat_to_matrix
from kroco_ros.sim.teaching import Demonstration, families
from kroco_ros.sim.teaching.audit import audit
from kroco_ros.sim.teaching.scenes import load_scenes
from kroco_ros.sim.teaching.sensor import WristLoad
from kroco_ros.sim.world import GRAVITY
from support.sim_checks import one_window

RATE = 100.0


def run(skill, seed, load=None, **kw):
    """Samples of one demonstration (sensor clean), with the plan phase of each, the
    turned joint's (angle, speed) where there is one, and the demonstration."""
    d = Demonstration(skill, seed, rate_hz=RATE, lead=0.5, tail=0.4, load=load, **kw)
    d.force_bias[:] = 0.0
    d.torque_bias[:] = 0.0
    d.force_noise = d.torque_noise = 0.0
    rows, phases, joint = [], [], []
    try:
        while not d.finished:
            rows.append(d.step())
            phases.append(d.plan.phase_at(d.t_start + d.k / RATE)[0])
            if 'valve' in d.scene.env.bodies:
                joint.append(d.client.getJointState(d.scene.env.bodies['valve'], 0)[:2])
        rest = None
        if d.part is not None:
            rest = d.client.getBasePositionAndOrientation(d.part.id)
    finally:
        d.close()
    x = {f: np.array([getattr(s, f) for s in rows]) for f in rows[0].__dataclass_fields__}
    x['phase'] = np.array(phases)
    x['joint'] = np.array(joint)
    x['part_rest'] = rest
    return d, x


def world(d, x):
    """Force, moment (about the sensor point), TCP position and the sensor point, world."""
    R = d.robot.R_base
    f, m = x['force'] @ R.T, x['torque'] @ R.T
    p = x['position'] @ R.T + d.robot.base_pos
    z = np.einsum('ij,njk->nik', R, quat_to_matrix(x['orientation']))[:, :, 2]
    sensor = p - z * (d.tool.tcp_offset - d.robot.sensor_offset)
    return f, m, p, sensor


def test_the_families_are_drawn_and_pick_their_environments():
    cfg = load_scenes()
    assert families.check() == []
    for dim, skill in (('turning', 'turn'), ('path', 'contour'), ('ending', 'insert')):
        assert dim in families.dimensions(skill)
        seen = Counter()
        for k in range(120):
            rng = np.random.default_rng((3, k))
            env, values = families.choose(skill, rng, rng.spawn(1)[0])
            seen[values[dim]] += 1
            if families.implied(dim):
                assert families.tags(env).get(dim, families.default(dim)) == values[dim]
                assert env in cfg['skills'][skill]['environments']
        drawn = {v for v, p in families.spec()[dim]['values'].items() if float(p) > 0}
        assert set(seen) == drawn, (dim, seen)


@pytest.mark.parametrize(
    ('env', 'value'), [('lever', 'lever'), ('machine_lever', 'lever'), ('crank', 'crank')]
)
def test_a_lever_or_crank_turns_against_its_friction(env, value):
    """The hand follows the arc (a lever) or the circle (a crank); the wrist's moment about
    the joint's axis is the joint's friction, opposing the turn, and the force on the hand
    opposes its motion: the friction dissipates what the hand does."""
    d, x = run('turn', 2, environment=env)
    p = d.scene.env.params
    assert d.plan.info['family_turning'] == value and d.scene.families['turning'] == value
    assert d.tool.name == 'gripper'
    asked = d.plan.info['angle']
    turning = x['phase'] == 4  # approach x2, settle, close, turn
    q = x['joint'][turning, 0]
    assert 0.9 * abs(asked) < abs(q[-1] - q[0]) < 1.1 * abs(asked) and (q[-1] - q[0]) * asked > 0
    f, m, pos, sensor = world(d, x)
    tau = np.einsum('ij,j->i', m + np.cross(sensor - p['pivot'], f), p['axis'])[turning]
    mid = slice(len(tau) // 4, 3 * len(tau) // 4)
    assert np.all(np.sign(tau[mid]) == -np.sign(asked))
    friction = p['friction_torque']
    assert abs(np.median(np.abs(tau[mid])) - friction) < 0.1 * friction
    v = np.gradient(pos, axis=0) * RATE
    power = np.sum(f * v, axis=1)[turning][mid]
    assert np.median(power) < 0.0 and np.mean(power < 0.0) > 0.9
    # Held through the turn, let go after it.
    assert set(x['grasp_status'][turning][5:]) == {1}
    assert x['grasp_status'][-1] != 1 and x['gripper_width'][-1] < x['gripper_width'][turning].min()
    one_window(d, x, 2)


@pytest.mark.parametrize('tool', ['cylinder', 'bar'])
def test_a_contour_round_a_free_form_outline_presses_against_its_side(tool):
    """Sideways against the block's side along the outline's normal (not down, as a
    press-and-slide), with the target force; friction along the path opposes the motion."""
    d, x = run('contour', 1, environment='free_form', tool=tool)
    assert d.plan.info['family_path'] == 'free_form'
    path = x['phase'] == 4  # approach x3, onto the surface, the path
    assert path.sum() > 50
    f, _, pos, _ = world(d, x)
    f, pos = f[path], pos[path]
    pts = d.plan.info['path']
    # The outline's outward normal at the nearest point of the planned path.
    nearest = np.argmin(np.linalg.norm(pos[:, None, :2] - pts[None, :, :2], axis=2), axis=1)
    seg = np.diff(pts[:, :2], axis=0)
    t = seg[np.minimum(nearest, len(seg) - 1)]
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    out = pts[nearest, :2] - d.scene.env.centre[:2]
    n = np.column_stack([t[:, 1], -t[:, 0]])
    n *= np.sign(np.sum(n * out, axis=1))[:, None]  # outward
    normal = np.sum(f[:, :2] * n, axis=1)
    target = d.plan.info['force']
    assert abs(np.median(normal) - target) < 0.1 * target  # from the block into the tool
    # Vertically at most friction (the side's 0.3 times the normal force): the hand's
    # unsteadiness up and down; nothing presses down.
    assert np.percentile(np.abs(f[:, 2]), 95) < 0.35 * target
    along = np.sum(f[:, :2] * t, axis=1)
    v = np.sum((np.gradient(pos, axis=0) * RATE)[:, :2] * t, axis=1)
    moving = np.abs(v) > 0.01
    assert moving.sum() > 30
    assert np.median(along[moving] * np.sign(v[moving])) < -0.5 * 0.3 * target  # mu 0.3
    one_window(d, x, 1)


def test_the_peg_is_let_go_in_its_hole():
    """Pressed home and let go: the peg stays upright on the hole's bottom, the fingers
    open and the grasp reads no object; the contact ends when the fingers leave it."""
    d, x = run(
        'insert',
        2,
        environment='peg_hole',
        tool='cylinder',
        families_given={'ending': 'let_go', 'search': 'none'},
    )
    assert d.plan.info['family_ending'] == 'let_go' and d.tool.loose
    assert d.robot.has_tool_link is False and d.part is not None and not d.part.held
    env = d.scene.env.params
    bottom = env['bottom'] - d.mounting['base_height']  # base frame
    assert abs(x['position'][:, 2].min() - bottom) < 0.005
    pos, orn = x['part_rest']
    axis = quat_to_matrix(np.array(orn))[:, 2]
    assert abs(axis[2]) > 0.995  # upright
    tip = pos[2] - d.tool.length / 2
    assert abs(tip - env['bottom']) < 0.003  # on the bottom
    assert np.linalg.norm(np.asarray(pos[:2]) - d.scene.env.centre[:2]) < 0.004  # in the hole
    assert x['grasp_status'][0] == 1 and x['grasp_status'][-1] == -1
    assert x['gripper_width'][-1] < 0.05  # open
    ann = d.annotation()
    release = d.plan.phase_start(int(d.plan.info['release_phase'])) + d.t0
    assert release < ann.end < release + 0.8
    one_window(d, x, 2)


def test_the_sensor_no_longer_carries_the_part_once_let_go():
    """With a sensor that carries every weight (WristLoad), the free motion before the
    contact reads the part's weight more than after it is let go; the published wrench
    (weights compensated) reads nothing in free motion either side."""
    given = {'ending': 'let_go', 'search': 'none'}
    kw = dict(environment='peg_hole', tool='cylinder', families_given=given)
    d, x = run('insert', 4, load=WristLoad(), **kw)
    ann = d.annotation()
    before, after = x['t'] < ann.start - 0.05, x['t'] > ann.end + 0.05
    assert before.sum() > 10 and after.sum() > 10
    f = x['force'] @ d.robot.R_base.T
    weight = GRAVITY * d.tool.mass
    drop = np.median(f[after, 2]) - np.median(f[before, 2])
    assert abs(drop - weight) < 0.1 * weight, (drop, weight)
    e, y = run('insert', 4, **kw)
    ann = e.annotation()
    free = (y['t'] < ann.start - 0.05) | (y['t'] > ann.end + 0.05)
    assert np.linalg.norm(y['force'][free], axis=1).max() < 0.5


# ------------------------------------------------------------------------------------
# The physics audit (sim/teaching/audit.py: the contacts' power on the robot at every
# physics step) on each family's demonstration.

AUDITED = {
    'lever': ('turn', 'lever', 'gripper', None),
    'machine_lever': ('turn', 'machine_lever', 'gripper', None),
    'crank': ('turn', 'crank', 'gripper', None),
    'free_form': ('contour', 'free_form', 'cylinder', None),
    'let_go': ('insert', 'peg_hole', 'cylinder', {'ending': 'let_go', 'search': 'none'}),
}


@pytest.mark.parametrize('case', list(AUDITED))
def test_the_audit_finds_friction_dissipating_and_no_work_done_on_the_robot(case):
    skill, env, tool, given = AUDITED[case]
    d = Demonstration(
        skill, 1, rate_hz=1000.0, environment=env, tool=tool, lead=0.3, tail=0.2,
        families_given=given,
    )  # fmt: skip
    a = audit(d)
    lost = a.work(np.minimum(a.slip, 0.0))
    made = a.work(np.maximum(a.slip, 0.0))
    if case == 'let_go':
        # The robot touches only the part, which its fingers hold: nothing slides there,
        # the static grip carrying up to 18 N jitters (a few mJ either way, dissipating on
        # balance; the peg's friction on the hole's walls is the part's, not the robot's).
        # The part's weight does work as it is set down in the hole: not passive here.
        assert lost + made < 0.0 and made < 3e-3, (made, lost)
        return
    assert lost < -1e-4 and made <= 0.05 * -lost + 2e-4, (made, lost)
    done = np.cumsum(a.environment_power) * a.dt
    assert done.max() <= 1e-3, (done.max(), a.t[done.argmax()])
    # While it turns or slides the environment takes energy (the joint's friction).
    sel = a.phase == 4
    assert a.work(a.environment_power, sel) < -0.02
    # The published wrench's power is the contacts' (what is in contact moves with the
    # hand: the grasped handle, up to the fingers' give; the tool on the block's side).
    assert a.work(a.sensor, sel) == pytest.approx(a.work(a.environment_power, sel), rel=0.1)
