"""The insert, contour, turn and hand-over controllers (core/execution) on synthetic
wrench and pose streams: a point mass under the driver's Cartesian impedance law, in
front of an object the instance does not say the place of (it moved)."""

from __future__ import annotations

import math

import numpy as np

from kroco_ros.core.execution import Measured, make_controller
from kroco_ros.core.execution.following import NormalEstimate, normal_force
from kroco_ros.core.execution.inserting import _square_spiral
from kroco_ros.core.geometry import axis_angle_quat, quat_mul, rotvec_between
from kroco_ros.core.instances import SkillInstance

DOWN_Q = np.array([1.0, 0.0, 0.0, 0.0])
K, D, MASS, DT, SUB = 1500.0, 200.0, 2.0, 1e-3, 4  # the driver's gains; 250 Hz commands


class Point:
    """A point mass under the impedance law; `env(p, v)` -> (force, moment about p)."""

    def __init__(self, p0, env, seed=0):
        self.p, self.v = np.asarray(p0, float).copy(), np.zeros(3)
        self.q = DOWN_Q.copy()
        self.env, self.t = env, 0.0
        self.f, self.m = np.zeros(3), np.zeros(3)
        self.width = 0.7
        self.rng = np.random.default_rng(seed)

    def measured(self) -> Measured:
        n = self.rng.normal(0.0, 0.05, 3)
        return Measured(self.t, self.p.copy(), self.q.copy(), self.f + n, self.m.copy(), self.width)

    def run(self, ctl, max_s: float) -> list:
        cmds = []
        while self.t < max_s and ctl.phase not in ('done', 'failed', 'aborted'):
            cmd = ctl.step(self.measured())
            cmds.append((self.t, cmd))
            for _ in range(SUB):
                self.f, self.m = self.env(self.p, self.v)
                a = (K * (cmd.position - self.p) - D * self.v + cmd.force + self.f) / MASS
                self.v += a * DT
                self.p += self.v * DT
                self.t += DT
            self.q = cmd.orientation.copy()
        return cmds


def test_the_friction_along_the_motion_is_not_read_as_normal_force():
    n, u = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    f = 6.0 * n - 0.8 * 6.0 * u  # pressed 6 N, sliding along +x on friction 0.8
    assert np.allclose(normal_force(f, 0.02 * u), 6.0 * n)
    assert np.allclose(normal_force(f, 0.001 * u), f)  # standing: nothing to take out
    est = NormalEstimate(np.array([0.0, 0.0, 1.0]))
    for _ in range(50):
        est.update(np.array([0.0, 0.2, 0.1]), np.zeros(3))  # too weak to say
    assert np.allclose(est.n, [0.0, 0.0, 1.0])


def _hand_over(threshold=8.0) -> SkillInstance:
    return SkillInstance(
        1,
        'hand_over',
        motion_direction=np.array([1.0, 0.0, 0.0]),
        threshold=threshold,
        duration_s=1.0,
        time_limit_s=4.0,
        task_position=np.array([0.5, 0.0, 0.3]),
    )


def _run_hand_over(force):
    """A person pulling along +x from 1.0 s, rising over 0.2 s to `force`."""
    ctl = make_controller(_hand_over())
    plant = Point([0.5, 0.0, 0.3], None)

    def pulled(p, v):
        s = min(max((plant.t - 1.0) / 0.2, 0.0), 1.0)
        return np.array([force * s, 0.0, 0.0]), np.zeros(3)

    plant.env = pulled
    cmds = plant.run(ctl, 20.0)
    opened = [t for t, c in cmds if c.opening == 0.0]
    return ctl, opened


def test_a_hand_over_lets_go_once_pulled_above_its_threshold_and_never_without():
    ctl, opened = _run_hand_over(12.0)
    assert ctl.phase == 'done' and opened
    # 12 N rising from 1.0 s over 0.2 s crosses 8 N at 1.133 s; 3 samples, then open.
    assert 1.133 <= opened[0] <= 1.133 + 0.05
    for weak in (0.0, 4.0, 7.5):
        ctl, opened = _run_hand_over(weak)
        assert not opened and ctl.phase == 'failed' and 'time limit' in ctl.reason


def _hole_env(centre, top=0.05, depth=0.04, r_peg=0.0125, half=0.0135, k_s=3e4):
    """A flat part with a round hole at `centre` (x, y); a peg of radius r_peg pressed on
    it is supported by the rim away from the hole (centre of pressure there), drops in
    within the clearance."""
    c = np.asarray(centre, float)

    def env(p, v):
        off = p[:2] - c
        e = float(np.linalg.norm(off))
        floor = top - depth if e < half - r_peg else top
        pen = floor - p[2]
        if pen <= 0:
            return np.zeros(3), np.zeros(3)
        fz = k_s * pen - 50.0 * min(v[2], 0.0)
        f = np.array([0.0, 0.0, max(fz, 0.0)])
        cop = np.zeros(3)
        if half - r_peg <= e < half + r_peg:  # partly over the hole: the rim carries it
            cop[:2] = off / e * min(r_peg, 0.5 * (e + r_peg - half) + 0.004)
        # The moment about the sensor point 0.2 m up the axis (the lever the controller
        # does not know): r x F.
        return f, np.cross(cop + [0, 0, -0.2], f)

    return env


def _insert(depth=0.04) -> SkillInstance:
    return SkillInstance(
        2,
        'insert',
        contact_normal=np.array([0.0, 0.0, 1.0]),
        motion_direction=np.array([0.0, 0.0, -1.0]),
        force=8.0,
        distance=depth,
        duration_s=3.0,
        time_limit_s=14.0,
        task_position=np.array([0.5, 0.0, 0.05]),
    )


def test_the_search_spiral_covers_the_moved_objects_disc():
    pts = np.array(_square_spiral(0.025, 0.065))
    grid = np.stack(np.meshgrid(np.linspace(-0.05, 0.05, 21), np.linspace(-0.05, 0.05, 21)), -1)
    far = np.min(np.linalg.norm(grid.reshape(-1, 1, 2) - pts[None], axis=2), axis=1)
    assert far.max() <= 0.025 * math.sqrt(2) / 2 + 1e-9


def test_an_insert_finds_a_moved_hole_by_the_centre_of_pressure_and_goes_to_its_depth():
    hole = (0.515, -0.012)  # 1.9 cm from where the peg touches down
    plant = Point([0.5, 0.0, 0.11], _hole_env(hole))
    ctl = make_controller(_insert())
    plant.run(ctl, 80.0)
    assert ctl.phase == 'done', ctl.reason
    assert np.linalg.norm(plant.p[:2] - hole) < 0.003 or ctl.found > 0
    assert 0.0 < ctl.lever < 0.4  # fitted: 0.2 m up the axis
    assert len(ctl.cops) >= 2


def test_an_insert_with_no_hole_in_reach_fails_within_its_time():
    plant = Point([0.5, 0.0, 0.11], _hole_env((0.7, 0.0)))
    ctl = make_controller(_insert())
    plant.run(ctl, 200.0)
    assert ctl.phase == 'failed'
    assert 'no hole' in ctl.reason or 'time limit' in ctl.reason


def _post_env(centre, radius, mu=0.3, k_s=2e4):
    """An upright round post: a force along its radial normal where the tool's axis is
    closer than `radius`, friction against the motion."""
    c = np.asarray(centre, float)

    def env(p, v):
        off = p[:2] - c
        e = float(np.linalg.norm(off))
        pen = radius - e
        if pen <= 0:
            return np.zeros(3), np.zeros(3)
        n = np.array([off[0] / e, off[1] / e, 0.0])
        fn = k_s * pen
        vt = v - (v @ n) * n
        s = float(np.linalg.norm(vt))
        fr = -mu * fn * vt / s if s > 1e-4 else np.zeros(3)
        return fn * n + fr, np.zeros(3)

    return env


def test_a_contour_follows_a_moved_round_post_by_its_force():
    # Taught: a quarter round a post of 5 cm (with the tool's radius) at (0.55, 0),
    # starting on its -x side, going toward +y.
    r = 0.05
    a = np.linspace(0.0, np.pi / 2, 40)
    path = np.stack([-r * np.cos(a) + r, r * np.sin(a), 0 * a], 1)  # from the first contact
    inst = SkillInstance(
        3,
        'contour',
        contact_normal=np.array([-0.7071, 0.7071, 0.0]),
        motion_direction=np.array([0.7071, 0.7071, 0.0]),
        force=5.0,
        path=path,
        path_t=np.linspace(0.0, 4.0, 40),
        duration_s=4.0,
        time_limit_s=17.0,
        task_position=np.array([0.5, 0.0, 0.05]),
    )
    centre = (0.56, -0.01)  # moved 1 cm along x and -1 cm along y
    plant = Point([0.5 - 0.06 * 0.7071, 0.06 * 0.7071, 0.05], _post_env(centre, r))
    ctl = make_controller(inst)
    gaps = []
    env = plant.env

    def watch(p, v):
        if ctl.phase == 'skill':
            gaps.append(np.linalg.norm(p[:2] - centre) - r)
        return env(p, v)

    plant.env = watch
    plant.run(ctl, 40.0)
    assert ctl.phase == 'done', ctl.reason
    gaps = np.array(gaps)
    assert len(gaps) > 100 and np.all(np.abs(gaps) < 0.003)
    assert ctl.gone >= ctl.length


def test_a_turn_grasps_for_the_handle_and_turns_by_the_measured_angle():
    axis = np.array([0.0, 0.0, 1.0])
    inst = SkillInstance(
        4,
        'turn',
        rotation_axis=axis,
        angle=1.0,
        torque=1.0,
        duration_s=2.0,
        time_limit_s=11.0,
        task_position=np.array([0.5, 0.0, 0.12]),
    )
    handle = np.array([0.52, 0.015])  # moved: only the second row of the grid reaches it
    plant = Point([0.5, 0.0, 0.18], lambda p, v: (np.zeros(3), np.zeros(3)))
    plant.width = 0.0
    ctl = make_controller(inst)
    orig = plant.measured

    def measured():
        m = orig()
        last = getattr(plant, 'last_opening', None)
        if last == 1.0:
            near = np.linalg.norm(plant.p[:2] - handle) < 0.012 and plant.p[2] < 0.125
            plant.width = 0.7 if near else 1.0
        elif last == 0.0:
            plant.width = 0.0
        return m

    plant.measured = measured
    cmds = []
    while plant.t < 200.0 and ctl.phase not in ('done', 'failed'):
        cmd = ctl.step(plant.measured())
        cmds.append(cmd)
        if cmd.opening is not None:
            plant.last_opening = cmd.opening
        for _ in range(SUB):
            a = (K * (cmd.position - plant.p) - D * plant.v + cmd.force) / MASS
            plant.v += a * DT
            plant.p += plant.v * DT
            plant.t += DT
        # The handle's friction: the hand lags the commanded turn by 0.05 rad.
        lag = rotvec_between(plant.q, cmd.orientation) @ axis
        step = max(min(lag - 0.05, 0.4 * SUB * DT), 0.0) if ctl.phase == 'skill' else lag
        plant.q = quat_mul(axis_angle_quat(axis, step), plant.q)
    assert ctl.phase == 'done', ctl.reason
    assert ctl.tries >= 1  # the first point missed
    assert abs(ctl.turned - 1.0) <= 0.02
