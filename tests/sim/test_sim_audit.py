"""The simulator's physics against first principles (issue 19), as tests of the simulator.

- The rule the wrist sensor's contact sum relies on (friction in `getContactPoints` acts
  on the robot, created first) against Newton's law, for every kind of body the scenes
  build, and the compound shape it fails for, which no scene may build.
- Friction dissipates and a passive environment does no net work on the robot.
- Pressing and pushing forces point from the environment into the robot.
- A still tool in free air reads nothing once its payload is compensated; with the
  sensor's bias and noise on, it reads the bias drawn.
- One contact point gives m = r x f about the sensor point.

The power is the ground truth of sim/teaching/audit.py: the contact forces on the robot
times the velocity of the robot's point at each contact, every physics step. That, not
the recorded force times the tool centre point's velocity, is the environment's power on
the robot (it includes the moment's share, all of a turn's); the tests check that the
published wrench's power about the sensor point agrees with it. One short demonstration
per skill (two inserts), each simulated once for the whole module.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('pybullet')

import pybullet as pb

from kroco_ros.core.conditioning import identify_payload
from kroco_ros.core.geometry import quat_to_matrix
from kroco_ros.sim.teaching.audit import Audit, audit
from kroco_ros.sim.teaching.environments import build, check_plain_shapes
from kroco_ros.sim.teaching.holes import make_hole
from kroco_ros.sim.teaching.motion import CONTACT
from kroco_ros.sim.teaching.scenes import load_scenes
from kroco_ros.sim.teaching.sensor import WristLoad, still_poses
from kroco_ros.sim.teaching.session import Demonstration
from kroco_ros.sim.tools import load_tools
from kroco_ros.sim.world import GRAVITY, new_client

# One worker for the whole module (pytest.ini): _audit simulates each case once for all
# the tests that check it.
pytestmark = pytest.mark.xdist_group('sim_audit')

SIM = Path(__file__).resolve().parents[2] / 'src' / 'kroco_ros' / 'sim'

# ------------------------------------------------------------------------------------
# The reporting rule, against Newton's law: a 1 kg box created first (as the robot is)
# slides at 0.3 m/s over a body the scenes build; the friction reported on it, taken as
# the sensor takes it, must be what decelerates it.

BOX_HALF = 0.01


def _slide(env_name: str | None, compound: bool = False):
    """The friction reported on the sliding box along its motion and its mass times its
    acceleration, both averaged over 30 ms of sliding [N]."""
    c = new_client(1000.0)
    try:
        col = c.createCollisionShape(pb.GEOM_BOX, halfExtents=[BOX_HALF] * 3)
        box = c.createMultiBody(1.0, col, -1, [0, 0, 5.0])
        c.changeDynamics(box, -1, lateralFriction=1.0, linearDamping=0, angularDamping=0)
        centre = np.array([0.5, 0.0, 0.0])
        if compound:
            floor = c.createCollisionShapeArray(
                [pb.GEOM_BOX] * 2,
                halfExtents=[[0.3, 0.3, 0.01]] * 2,
                collisionFramePositions=[[0, 0, 0], [2, 0, 0]],
            )
            b = c.createMultiBody(0, floor, -1, list(centre - [0, 0, 0.01]))
            c.changeDynamics(b, -1, lateralFriction=0.5)
            start = centre.copy()
        else:
            _, env = build(c, lambda: None, env_name, np.random.default_rng(1), centre)
            start = centre + [0, -0.02, 0]
            if env.kind == 'hole':
                make_hole(c, env, load_tools()['cylinder'], 0.0)
                # On top of the +x wall (stave), sliding along it.
                start = centre + [env.params['half_widths'][0] + 0.02, -0.005, 0]
            top = {'form': env.params.get('radius', 0.0)}.get(env.kind, env.params.get('top', 0.0))
            start[2] = top
        c.resetBasePositionAndOrientation(box, list(start + [0, 0, BOX_HALF]), [0, 0, 0, 1])
        for _ in range(20):  # settle on it
            c.stepSimulation()
        c.resetBaseVelocity(box, [0, 0.3, 0], [0, 0, 0])
        reported = ma = 0.0
        v0 = 0.3
        for _ in range(30):
            c.stepSimulation()
            v = c.getBaseVelocity(box)[0][1]
            for cp in c.getContactPoints(bodyA=box):
                # Exactly the sensor's rule (robot.py): friction on A as reported.
                reported += cp[10] * cp[11][1] + cp[12] * cp[13][1]
            ma += 1.0 * (v - v0) * 1000.0
            v0 = v
        return reported / 30, ma / 30
    finally:
        c.disconnect()


@pytest.mark.parametrize(
    'env', ['table', 'block', 'wooden_form', 'box_edges', 'peg_hole', 'round_hole', 'sliding_part']
)
def test_reported_friction_on_the_first_body_decelerates_it(env):
    reported, ma = _slide(env)
    assert ma < -0.5  # it slid, and friction slowed it (mu m g: 1.5-4.9 N)
    assert reported == pytest.approx(ma, rel=0.05, abs=0.02), (reported, ma)


def test_a_compound_shape_reports_friction_flipped_and_no_scene_builds_one():
    # PyBullet's trap (docs/simulation.md "Other PyBullet traps"): the same deceleration,
    # the friction reported on the other body with the wrong sign.
    reported, ma = _slide(None, compound=True)
    assert ma < -0.5
    assert reported == pytest.approx(-ma, rel=0.05)
    c = new_client(1000.0)
    try:
        col = c.createCollisionShapeArray([pb.GEOM_BOX] * 2, halfExtents=[[0.1] * 3] * 2)
        c.createMultiBody(0, col, -1, [0, 0, 0])
        with pytest.raises(ValueError, match='compound'):
            check_plain_shapes(c)
    finally:
        c.disconnect()
    # And the simulator's source never asks for one.
    call = re.compile(r'createCollisionShapeArray\s*\(')
    users = [p for p in SIM.rglob('*.py') if call.search(p.read_text())]
    assert not users, users


# ------------------------------------------------------------------------------------
# Demonstrations sensed at every physics step, with the ground truth beside them.

CASES = {
    'touch': ('table', 'cylinder'),
    'press': ('block', 'bar'),
    'press_and_slide': ('surface_wood', 'cylinder'),
    'contour': ('wooden_form', 'bar'),
    'insert': ('peg_hole', 'cylinder'),
    'insert_rail': ('sliding_part', 'cylinder'),
    'turn': ('valve', 'gripper'),
    'push': ('loose_box', 'gripper'),
}
PASSIVE = list(CASES)  # hand-over is not: a person pulls


@functools.cache
def _audit(case: str) -> Audit:
    env, tool = CASES[case]
    skill = case.removesuffix('_rail')
    # The peg pulled out again (the ending family's default; a let-go peg's audit is in
    # test_sim_families_b.py).
    given = {'ending': 'withdrawn'} if skill == 'insert' else None
    d = Demonstration(
        skill,
        1,
        rate_hz=1000.0,
        environment=env,
        tool=tool,
        lead=0.3,
        tail=0.2,
        demo_id=0,
        families_given=given,
    )
    return audit(d)


def _contact(a: Audit) -> np.ndarray:
    return np.array([k == CONTACT for k in a.kind])


@pytest.mark.parametrize('case', PASSIVE)
def test_friction_dissipates(case):
    a = _audit(case)
    # Friction's power relative to the environment's surface: never generating energy,
    # but for the solver's residue in single steps (at most 5 % of what it dissipates).
    lost = a.work(np.minimum(a.slip, 0.0))
    made = a.work(np.maximum(a.slip, 0.0))
    assert lost < -1e-4, lost
    assert made <= 0.05 * -lost + 2e-4, (made, lost)


# The phases in which the tool slides or turns (the plans' phase numbers).
SLIDING = {'press_and_slide': (4,), 'contour': (4,), 'insert': (3, 4, 6), 'insert_rail': (3, 4, 6)}
SLIDING.update(turn=(3,), push=(3,))


@pytest.mark.parametrize('case', PASSIVE)
def test_a_passive_environment_does_no_net_work_on_the_robot(case):
    a = _audit(case)
    p = a.environment_power
    # Passivity: the environment starts unloaded and stores no negative energy, so at no
    # time has it given the robot more than it took; what it gives back at a release (a
    # lift, letting go, the peg leaving the hole) is bounded by what it stored.
    done = np.cumsum(p) * a.dt
    assert done.max() <= 1e-3, (done.max(), a.t[done.argmax()], a.phase[done.argmax()])
    assert a.work(p, _contact(a)) <= 1e-3, a.work(p, _contact(a))
    if case in SLIDING:
        # While it slides or turns, the environment takes energy (friction, the turned
        # spindle, the pushed box), whatever the teacher's tremor.
        sel = np.isin(a.phase, SLIDING[case])
        assert a.work(p, sel) < -0.02, a.work(p, sel)


@pytest.mark.parametrize('case', ['press_and_slide', 'contour', 'insert', 'insert_rail', 'push'])
def test_the_published_wrench_has_the_contacts_power(case):
    # The wrench about the sensor point times the hand's twist is the contacts' power
    # while everything in contact moves with the hand (a held tool, fingers still).
    a = _audit(case)
    w_env, w_sensor = a.work(a.environment_power), a.work(a.sensor)
    assert w_sensor == pytest.approx(w_env, rel=0.02, abs=1e-3)


def _z(a: Audit, sel) -> np.ndarray:
    return a.force[sel, 2]  # the base only yaws: its z is the table's normal


@pytest.mark.parametrize('case', ['touch', 'press', 'press_and_slide'])
def test_a_surface_pushes_back_along_its_normal(case):
    a = _audit(case)
    hold = a.phase == 3  # approach, descent, ramp, hold
    f = a.force[hold]
    assert hold.sum() > 50 and np.all(_z(a, hold) > 1.0), _z(a, hold).min()
    # Sideways at most what friction holds (Coulomb: the tool's 1 times the surface's).
    mu = a.info.get('friction', load_scenes()['world']['table_friction'])
    lateral = np.linalg.norm(f[:, :2], axis=1)
    assert np.all(lateral <= 1.02 * mu * f[:, 2] + 0.02), (lateral / f[:, 2]).max()
    # The contacts' normal forces, from the environment into the robot, carry it.
    n = a.normal_force[hold]
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    assert np.all(np.sum(f * n, axis=1) > 0.85 * np.linalg.norm(f, axis=1))


def test_sliding_friction_opposes_the_slide():
    a = _audit('press_and_slide')
    v = a.velocity[:, :2]
    sliding = (np.linalg.norm(v, axis=1) > 0.02) & (a.force[:, 2] > 2.0)
    assert sliding.sum() > 500
    f = a.force[sliding, :2]
    cos = (
        np.sum(f * v[sliding], axis=1)
        / np.linalg.norm(f, axis=1)
        / np.linalg.norm(v[sliding], axis=1)
    )
    assert np.all(cos < -0.9), cos.max()


def test_a_contour_presses_along_the_forms_outward_normal():
    a = _audit('contour')
    path = a.phase == 4
    # The form is a half cylinder along the table's y (base frame z is the table's: the
    # base only yaws).
    R = a.info['R_base']
    n = a.normal_force[path]
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    f = a.force[path]
    along = np.sum(f * n, axis=1)
    assert np.all(along > 0.9 * np.linalg.norm(f, axis=1)), along.min()
    # The normal the contacts report is the form's own: square to its axis (y) and up.
    ny = n @ (R.T @ [0.0, 1.0, 0.0])
    assert np.all(np.abs(ny) < 0.05) and np.all(n[:, 2] > 0.5)


@pytest.mark.parametrize('case', ['insert', 'insert_rail'])
def test_friction_on_a_peg_in_a_hole_resists_it(case):
    # Issue 19: with the compound hole the wrist felt about 1.5 N down while the peg went
    # down and 1-3 N up while it was pulled out. The walls' friction opposes the motion.
    a = _audit(case)
    vz = a.velocity[:, 2]
    touching = np.linalg.norm(a.force, axis=1) > 0.5
    down = np.isin(a.phase, (3, 4)) & (vz < -0.005) & touching  # into the hole, on a wall
    up = (a.phase == 6) & (vz > 0.005) & touching  # pulled out, still on the wall
    assert down.sum() > 100 and up.sum() > 100, (down.sum(), up.sum())
    assert np.median(_z(a, down)) > 0.3, np.median(_z(a, down))
    assert np.median(_z(a, up)) < -0.3, np.median(_z(a, up))
    # Where the peg slides, the walls' friction takes energy, going in and coming out.
    assert a.work(a.environment_power, down) < 0.0 and a.work(a.environment_power, up) < 0.0
    # At the bottom the floor pushes the peg up with what the teacher presses.
    hold = a.phase == 5
    assert np.all(_z(a, hold) > 0.5 * a.info['force'])


def test_a_pushed_box_pushes_back():
    a = _audit('push')
    pushing = (a.phase == 3) & (np.linalg.norm(a.force, axis=1) > 0.5)
    u = a.info['R_base'].T @ np.asarray(a.info['push_dir'])
    along = a.force[pushing] @ u
    assert pushing.sum() > 500 and np.all(along < 0.0), along.max()


def test_a_turned_valve_resists_the_turn():
    a = _audit('turn')
    turning = a.phase == 3
    w = a.omega[turning, 2]
    mz = a.torque[turning, 2]
    fast = np.abs(w) > 0.2
    assert fast.sum() > 200
    assert np.all(mz[fast] * w[fast] < 0.0)


# ------------------------------------------------------------------------------------
# A still tool in free air.

TILTS = ((0, 0), (35, 0), (-35, 0), (0, 35), (25, 25), (45, -20), (-20, -45))
FIT = 5  # the first five still poses identify the payload; the others are new orientations
MOVE_S, HOLD_S, STILL_RATE = 1.0, 1.0, 100.0


def _still(load: WristLoad):
    """Every sample held still in each tilt, and which tilt: (tilt, orientation, force,
    torque). The arm still rings by a degree or so after each move; the sensor model and
    the compensation both follow the orientation sample by sample."""
    s = still_poses(
        load_tools()['bar'], load, TILTS, rate_hz=STILL_RATE, move_s=MOVE_S, hold_s=HOLD_S
    )
    per = round((MOVE_S + HOLD_S) * STILL_RATE)
    k = np.arange(len(s['t']))
    held = k % per >= round(MOVE_S * STILL_RATE)
    return k[held] // per, s['orientation'][held], s['force'][held], s['torque'][held]


def _identify(q, f, m):
    return identify_payload(q, f, m, gravity=(0.0, 0.0, -GRAVITY))


def test_a_still_tool_reads_nothing_once_its_weight_is_compensated():
    tilt, q, f, m = _still(WristLoad())  # its weight; the sensor's bias and noise off
    fit = tilt < FIT
    p = _identify(q[fit], f[fit], m[fit])
    fc, mc = p.subtract(f, m, q)
    for k in range(len(TILTS)):  # also in the orientations it was not identified in
        sel = tilt == k
        assert np.linalg.norm(fc[sel], axis=1).max() < 0.2, (TILTS[k], fc[sel])
        assert np.linalg.norm(mc[sel], axis=1).max() < 0.02, (TILTS[k], mc[sel])


def test_the_drawn_bias_is_what_a_still_tool_reads():
    # The bias and noise of sim/scenes.yaml's sensor, drawn as a demonstration draws them,
    # fixed to the sensor.
    s = load_scenes()['sensor']
    rng = np.random.default_rng(19)
    bias_f = rng.normal(0.0, s['force_bias'], 3)
    bias_m = rng.normal(0.0, s['torque_bias'], 3)
    load = WristLoad(
        force_bias=tuple(bias_f),
        torque_bias=tuple(bias_m),
        force_noise=s['force_noise'],
        torque_noise=s['torque_noise'],
    )
    _, q, f, m = _still(load)
    p = _identify(q, f, m)
    assert np.all(np.abs(np.asarray(p.force_bias) - bias_f) < 0.05), (p.force_bias, bias_f)
    assert np.all(np.abs(np.asarray(p.torque_bias) - bias_m) < 0.005), (p.torque_bias, bias_m)


def test_a_demonstration_reads_its_drawn_bias_in_free_air_in_the_sensors_frame():
    # The simulated sensor's own bias (sim/scenes.yaml) is fixed to the sensor: before the
    # valve is grasped and after the hand turned it and let go, in two orientations, the
    # free tool reads the drawn bias in the hand's frame (contact sums carry no weight).
    d = Demonstration('turn', 1, rate_hz=100.0, environment='valve', tool='gripper')
    rows = []
    try:
        while not d.finished:
            s = d.step()
            rows.append((s.t, s.force, s.torque, s.orientation))
        ann = d.annotation()
        bias_f, bias_m = d.force_bias.copy(), d.torque_bias.copy()
    finally:
        d.close()
    t = np.array([r[0] for r in rows])
    for sel in (t < ann.start - 0.1, t > ann.end + 0.1):
        assert sel.sum() > 20
        R = quat_to_matrix(np.array([r[3] for r in rows])[sel])  # base <- hand (sensor)
        f = np.einsum('nji,nj->ni', R, np.array([r[1] for r in rows])[sel])
        m = np.einsum('nji,nj->ni', R, np.array([r[2] for r in rows])[sel])
        assert np.all(np.abs(f.mean(axis=0) - bias_f) < 0.05), (f.mean(axis=0), bias_f)
        assert np.all(np.abs(m.mean(axis=0) - bias_m) < 0.005), (m.mean(axis=0), bias_m)
    turned = quat_to_matrix(rows[-1][3]).T @ quat_to_matrix(rows[0][3])
    assert np.arccos(np.clip((np.trace(turned) - 1) / 2, -1, 1)) > 0.4  # two orientations


# ------------------------------------------------------------------------------------
# One contact point: a tilted cylinder's rim touching the table.


def test_one_contact_point_gives_r_cross_f_about_the_sensor_point():
    a = _audit('touch')
    one = (a.points == 1) & (np.linalg.norm(a.force, axis=1) > 1.0)
    assert one.sum() > 200
    m = a.info['mounting']
    R = quat_to_matrix(a.orientation[one])
    z = R[:, :, 2]  # the hand's (the tool's) axis, base frame
    # The sensor point from the published pose and the mounting: the tool centre point
    # back along the tool's axis to `sensor_offset` from the flange.
    sensor = a.position[one] + z * (m['sensor_offset'] - m['tcp_offset'])
    r = a.where[one] - sensor
    f = a.force[one]
    np.testing.assert_allclose(a.torque[one], np.cross(r, f), rtol=1e-5, atol=1e-6)
    # The point is where the tool is: on its tip's rim.
    tool = load_tools()['cylinder']
    local = np.einsum('nji,nj->ni', R, a.where[one] - a.position[one])
    assert np.all(np.abs(local[:, 2]) < 1e-3), np.abs(local[:, 2]).max()
    assert np.all(np.abs(np.hypot(local[:, 0], local[:, 1]) - tool.radius) < 1e-3)


def test_every_link_of_a_scene_has_the_friction_its_scene_gives():
    """A changeDynamics call on a link that also sets damping is ignored whole by PyBullet
    (measured): the hole's walls and the spindle heads kept the default 0.5."""
    from kroco_ros.sim.teaching.session import Demonstration

    for skill, env, key in (('insert', 'peg_hole', 'hole'), ('turn', 'dial', 'valve')):
        d = Demonstration(skill, (11, 0), rate_hz=50.0, environment=env, tool='cylinder')
        try:
            b = d.scene.env.bodies[key]
            want = d.scene.env.params['friction' if key == 'hole' else 'face_friction']
            links = range(-1, d.client.getNumJoints(b)) if key == 'hole' else (0,)
            got = [d.client.getDynamicsInfo(b, j)[1] for j in links]
            assert got == pytest.approx([want] * len(got)), (env, got, want)
        finally:
            d.close()
