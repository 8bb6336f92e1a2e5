"""Teaching-style families (issue 19 item 2, sim/teaching/families.py): drawn per
demonstration, stored with each dataset entry, and physically sane, on short runs."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('pybullet')

from kroco_ros.core.recognition.dataset import read_dataset, write_dataset
from kroco_ros.core.recognition.training import windows_from_dataset
from kroco_ros.sim.teaching import families
from kroco_ros.sim.teaching.generate import DemoSpec, simulate_one
from kroco_ros.sim.teaching.scenes import load_scenes
from support.sim_checks import one_window


def test_the_families_section_is_consistent():
    assert families.check() == []
    spec = families.spec()
    # `ending` last: added to insert after `search`, it leaves the searches drawn as before.
    assert list(spec) == ['surface', 'path', 'turning', 'search', 'ending']
    defaults = ['table', 'straight', 'grasp', 'none', 'withdrawn']
    assert [families.default(d) for d in spec] == defaults
    for d, s in spec.items():
        assert sum(float(p) for p in s['values'].values()) == pytest.approx(1.0), d


def test_default_values_leave_the_environment_draw_as_it_was():
    """The environment of a demonstration whose families are all default is the main
    stream's draw among the untagged environments, as before families existed; the
    families' own draws come from a child stream and take nothing from the main one."""
    cfg = load_scenes()
    for skill, choice in cfg['skills'].items():
        plain = [e for e in choice['environments'] if not families.tags(e)]
        for seed in range(5):
            rng, before = np.random.default_rng(seed), np.random.default_rng(seed)
            fam = rng.spawn(1)[0]
            given = {d: families.default(d) for d in families.dimensions(skill)}
            env, values = families.choose(skill, rng, fam, given=given)
            assert env == str(before.choice(plain)) and values == given
            assert rng.random() == before.random()  # the main stream goes on unchanged


def test_summary_names_the_non_default_values():
    assert families.summary({'surface': 'table', 'search': 'none'}) == 'plain'
    assert families.summary({'search': 'search', 'surface': 'wall'}) == 'wall+search'
    a = families.attrs({'family_surface': 'incline', 'family_search': 'none', 'force': 3.0})
    assert a == {'family_surface': 'incline', 'family_search': 'none', 'family': 'incline'}


def test_entries_store_their_families_and_read_them_back(tmp_path):
    """generate writes `family_<dim>` for every dimension of the skill and the summary
    `family`; the dataset reader and the training windows give it back."""
    it = simulate_one(DemoSpec(0, 'touch', 0, 5))
    dims = families.dimensions('touch')
    assert {k for k in it.attrs if k.startswith('family_')} == {f'family_{d}' for d in dims}
    values = {d: it.attrs[f'family_{d}'] for d in dims}
    assert it.attrs['family'] == families.summary(values)
    write_dataset(tmp_path / 'one.h5', [it])
    ds = read_dataset(tmp_path / 'one.h5')
    assert ds.interactions[0].family == it.attrs['family']
    assert windows_from_dataset(ds).families == [it.attrs['family']]


def test_values_are_drawn_with_their_probabilities():
    """Over many demonstrations' seeds each value comes up about as often as sim/scenes.yaml
    says (no simulation: the draw alone), and an implied value brings its environment."""
    for skill in ('touch', 'press', 'press_and_slide', 'insert'):
        counts: dict[str, dict[str, int]] = {}
        for k in range(400):
            rng = np.random.default_rng((0, 1, k))
            env, values = families.choose(skill, rng, rng.spawn(1)[0])
            for d, v in values.items():
                counts.setdefault(d, {}).setdefault(v, 0)
                counts[d][v] += 1
            for d, v in families.tags(env).items():
                assert values[d] == v, (env, values)
            if values.get('surface', 'table') == 'table':
                assert not families.tags(env)
        for d, seen in counts.items():
            for v, p in families.spec()[d]['values'].items():
                assert abs(seen.get(v, 0) / 400 - float(p)) < 0.075, (skill, d, v, seen)


# ------------------------------------------------------------------------------------
# Physics of each family, on short clean runs (no sensor bias or noise); segmentation
# with them added as the simulator adds them.

RATE = 100.0


def run(skill, seed, given, **kw):
    """Samples of one clean demonstration with the family values `given`, what it
    touched, and the demonstration."""
    from kroco_ros.core.samples import SAMPLE_FIELDS
    from kroco_ros.sim.teaching import Demonstration

    d = Demonstration(skill, seed, rate_hz=RATE, families_given=given, **kw)
    d.force_bias[:] = 0.0
    d.torque_bias[:] = 0.0
    d.force_noise = d.torque_noise = 0.0
    samples, bodies, phases = [], set(), []
    first = d.plan.target(d.t_start)
    ik_error = float(np.linalg.norm(d.robot.tcp_pos_w - first.position))
    try:
        while not d.finished:
            samples.append(d.step())
            phases.append(d.plan.phase_at(d.k / RATE)[0])
            bodies |= {cp[2] for cp in d.client.getContactPoints(bodyA=d.robot.id)} - {d.robot.id}
    finally:
        d.close()
    x = {f: np.array([getattr(s, f) for s in samples]) for f in SAMPLE_FIELDS}
    x['phase'] = np.array(phases)
    x['bodies'] = bodies
    x['ik_error'] = ik_error
    return d, x


def _one_window(d, x, seed=0):
    return one_window(d, x, seed, cover=0.8)


def _normal_base(d) -> np.ndarray:
    return d.robot.to_base(d.plan.info['normal'])


def _into_robot(d, x):
    """Every contact force points from the surface into the robot: along the surface's
    normal (base frame), never pulling."""
    n = _normal_base(d)
    f = x['force']
    touching = np.linalg.norm(f, axis=1) > 0.2
    assert touching.sum() > 20
    fn = f[touching] @ n
    assert np.all(fn > 0.0), fn.min()
    return n


@pytest.mark.parametrize(
    ('env', 'tool', 'seed'),
    [('wall', 'bar', 3), ('wall', 'gripper', 1), ('incline', 'cylinder', 2)],
)
def test_a_press_on_a_wall_or_incline_pushes_along_its_normal(env, tool, seed):
    """The hand follows the surface: the press holds its force along the surface's normal
    (into the robot), with little across it, the robot reaches the pose (IK), and only the
    board is touched (not the table below it)."""
    d, x = run('press', seed, {'surface': env, 'search': 'none'}, tool=tool)
    assert d.plan.info['family_surface'] == env
    tilt = np.degrees(d.scene.env.params['tilt'])
    assert (tilt == 90.0) if env == 'wall' else (15.0 <= tilt <= 45.0)
    assert x['ik_error'] < 0.002 and x['bodies'] == {d.scene.env.bodies['board']}
    n = _into_robot(d, x)
    target = d.plan.info['force']
    hold = x['phase'] == 3  # approach, descend, ramp, hold
    assert hold.sum() > 30
    f = x['force'][hold]
    fn = f @ n
    assert np.all(np.abs(fn - target) < 0.06 * target), (fn.min(), fn.max(), target)
    assert np.all(np.linalg.norm(f - np.outer(fn, n), axis=1) < 0.35 * target)
    # The hand's approach axis (its z) points into the surface, within the tool's tilt.
    from kroco_ros.core.geometry import quat_to_matrix

    z = quat_to_matrix(x['orientation'][hold])[:, :, 2]
    assert np.all(z @ -n > np.cos(np.radians(31.0)))
    _one_window(d, x)


@pytest.mark.parametrize(('env', 'seed'), [('wall', 0), ('incline', 1)])
def test_press_and_slide_on_a_wall_or_incline_dissipates_by_its_friction(env, seed):
    """Sliding along the face (up, down and across it), friction opposes the slide, is the
    face's friction times the normal force, and dissipates energy."""
    d, x = run('press_and_slide', seed, {'surface': env}, tool='cylinder')
    mu = d.scene.env.params['friction']
    n = _into_robot(d, x)
    v = np.gradient(x['position'], axis=0) * RATE
    vt = v - np.outer(v @ n, n)
    f = x['force']
    fn = f @ n
    ft = f - np.outer(fn, n)
    sliding = (np.linalg.norm(vt, axis=1) > 0.02) & (fn > 2.0)
    assert sliding.sum() > 30
    ratio = np.linalg.norm(ft[sliding], axis=1) / fn[sliding]
    assert abs(np.median(ratio) - mu) < 0.05 * max(mu, 0.3), (np.median(ratio), mu)
    power = np.sum(ft[sliding] * vt[sliding], axis=1)  # friction's power on the robot
    cos = power / np.linalg.norm(ft[sliding], axis=1) / np.linalg.norm(vt[sliding], axis=1)
    assert np.median(cos) < -0.95 and np.mean(power < 0.0) > 0.95
    if env == 'wall':  # some of the slide runs up or down the wall, against gravity's axis
        up = d.robot.to_base(np.array([0.0, 0.0, 1.0]))
        assert np.abs(vt[sliding] @ up).max() > 0.02
    _one_window(d, x)


@pytest.mark.parametrize('env', ['wall', 'incline'])
def test_a_touch_on_a_wall_or_incline_stays_light(env):
    d, x = run('touch', 4, {'surface': env, 'search': 'none'}, tool='gripper')
    _into_robot(d, x)
    a, b = _one_window(d, x)
    fn = np.linalg.norm(x['force'], axis=1)
    assert 2.5 < np.median(fn[a:b]) < 6.0 and x['t'][b - 1] - x['t'][a] < 1.5


@pytest.mark.parametrize(
    ('skill', 'env'), [('touch', 'table'), ('press', 'block'), ('press', 'wall')]
)
def test_a_search_feels_along_the_surface_then_touches_or_presses(skill, env):
    """Feeling for the edge or the button: the hand lands 1.5-3.5 cm off the spot, slides
    there lightly along a table axis (friction opposing it), then touches or presses; the
    whole is one contact window of the skill (the paper's segmentation: one contact)."""
    given = {'search': 'search', 'surface': 'wall' if env == 'wall' else 'table'}
    kw = {} if env == 'wall' else {'environment': env}
    d, x = run(skill, 6, given, tool='bar', **kw)
    info = d.plan.info
    assert info['family_search'] == 'search'
    start, spot = info['search_start'], info['contact_point']
    assert 0.015 <= np.linalg.norm(spot - start) <= 0.035
    a, b = _one_window(d, x)
    # The window begins where the hand landed, and the spot is within it.
    assert np.linalg.norm(x['position'][a] - d.robot.point_to_base(start)) < 0.01
    assert np.linalg.norm(x['position'][a:b] - d.robot.point_to_base(spot), axis=1).min() < 0.01
    slide = x['phase'] == 2  # approach, descend, the search slide
    assert slide.sum() > 20
    f = x['force'][slide]
    touching = np.linalg.norm(f, axis=1) > 2.0
    light = np.median(np.linalg.norm(f[touching], axis=1))
    assert light < 7.0 and (skill == 'touch' or light < 0.7 * info['force'])
    v = np.gradient(x['position'], axis=0)[slide] * RATE
    moving = touching & (np.linalg.norm(v, axis=1) > 0.005)
    assert moving.sum() > 10
    up = np.array([0.0, 0.0, 1.0])
    n = d.robot.to_base(info.get('normal', up))
    ft = f[moving] - np.outer(f[moving] @ n, n)
    assert np.median(np.sum(ft * v[moving], axis=1)) < 0.0  # friction opposes the slide
    travelled = np.linalg.norm(x['position'][slide][-1] - x['position'][slide][0])
    assert travelled > 0.8 * np.linalg.norm(spot - start)
    if skill == 'press':
        hold = x['phase'] == 4
        assert abs(np.median(np.linalg.norm(x['force'][hold], axis=1)) - info['force']) < (
            0.1 * info['force']
        )


@pytest.mark.parametrize(('env', 'tool'), [('peg_hole', 'cylinder'), ('socket', 'plug')])
def test_a_search_for_the_hole_slides_the_peg_round_the_rim_until_it_drops_in(env, tool):
    """Feeling for the hole: the peg is set down on the block beside the hole, slid along
    the rim (pressing lightly, friction opposing it) to where the hole is, drops in and
    reaches the bottom; one contact window of insert."""
    d, x = run('insert', 2, {'search': 'search', 'ending': 'withdrawn'}, tool=tool, environment=env)
    path = d.plan.info['search_path']
    rim = d.scene.env.centre
    # It lands clear of the hole (the peg all on the rim), at least 2.5 cm off its axis.
    assert np.abs(path[0, :2] - rim[:2]).max() > 0.025
    bottom = d.scene.env.params['bottom'] - d.mounting['base_height']  # base frame
    assert abs(x['position'][:, 2].min() - bottom) < 0.002
    assert set(x['grasp_status']) == {1}
    # The legs along the rim (path: the rim's keys, where the plain plan lands, the drop;
    # the last leg, onto the hole's edge, is the plain plan's feeling for the hole).
    along = np.isin(x['phase'], np.arange(2, 2 + len(path) - 3))
    f = x['force'][along]
    v = np.gradient(x['position'], axis=0)[along] * RATE
    moving = (np.linalg.norm(f, axis=1) > 2.0) & (np.linalg.norm(v[:, :2], axis=1) > 0.005)
    assert moving.sum() > 20
    assert np.all(f[moving, 2] > 0.0)  # the rim pushes the peg up
    assert np.median(np.sum(f[moving, :2] * v[moving, :2], axis=1)) < 0.0
    _one_window(d, x)


# ------------------------------------------------------------------------------------
# The simulator's first-principles audit (sim/teaching/audit.py, as test_sim_audit.py
# runs it on the plain teacher) on each family's demonstrations: sensed at every physics
# step, with PyBullet's own contact points beside the published wrench.

AUDITED = {
    'press_wall': ('press', 3, {'surface': 'wall', 'search': 'none'}, 'bar'),
    'slide_wall': ('press_and_slide', 0, {'surface': 'wall'}, 'cylinder'),
    'slide_incline': ('press_and_slide', 1, {'surface': 'incline'}, 'cylinder'),
    'touch_search': ('touch', 6, {'surface': 'table', 'search': 'search'}, 'bar'),
    'insert_search': ('insert', 2, {'search': 'search', 'ending': 'withdrawn'}, 'cylinder'),
}


@pytest.fixture(scope='module')
def audits():
    from kroco_ros.sim.teaching import Demonstration
    from kroco_ros.sim.teaching.audit import audit

    out = {}

    def get(case):
        if case not in out:
            skill, seed, given, tool = AUDITED[case]
            kw = {'environment': 'peg_hole'} if skill == 'insert' else {}
            d = Demonstration(
                skill,
                seed,
                rate_hz=1000.0,
                tool=tool,
                families_given=given,
                lead=0.3,
                tail=0.2,
                **kw,
            )
            # The friction the contacts have: the most of the environment's bodies' links
            # (the tool's is 1; Bullet multiplies the two). (The hole's walls keep
            # PyBullet's default 0.5: holes.py sets theirs with a base-only option.)
            c = d.client
            mu = max(
                c.getDynamicsInfo(b, j)[1]
                for k, b in d.scene.env.bodies.items()
                if k != 'table'
                for j in range(-1, c.getNumJoints(b))
            )
            out[case] = (audit(d), mu)
        return out[case]

    return get


@pytest.mark.parametrize('case', list(AUDITED))
def test_each_family_passes_the_physics_audit(audits, case):
    """Friction dissipates (but for the solver's residue in single steps), the passive
    environment never gives the robot more energy than it took, the contacts' normal
    forces point from the environment into the robot and carry the published force, and
    the published wrench has the contacts' power."""
    a, mu = audits(case)
    lost = a.work(np.minimum(a.slip, 0.0))
    made = a.work(np.maximum(a.slip, 0.0))
    assert lost < -1e-4 and made <= 0.05 * -lost + 2e-4, (made, lost)
    done = np.cumsum(a.environment_power) * a.dt
    assert done.max() <= 1e-3, done.max()
    touching = np.linalg.norm(a.force, axis=1) > 1.0
    n = a.normal_force[touching]
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    f = a.force[touching]
    # Within the friction cone about the normal (the tool's friction 1 times the surface's).
    cone = np.sum(f * n, axis=1) / np.linalg.norm(f, axis=1)
    assert np.median(cone) > 0.95 / np.sqrt(1.0 + mu**2), (np.median(cone), mu)
    assert np.mean(np.sum(f * n, axis=1) > 0.0) > 0.99
    if case != 'press_wall':  # it slides: the published wrench carries the contacts' work
        assert a.work(a.sensor) == pytest.approx(a.work(a.environment_power), rel=0.02, abs=1e-3)
