"""The skill controllers and the program runner (core/execution) against a fake plant: a
point mass under the same Cartesian impedance law as the driver's, touching a spring
surface (or pushing a box with Coulomb friction) that sits where the instance does not
say, since it was moved."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from kroco_ros.core.execution import (
    ExecutionLimits,
    Measured,
    Move,
    Program,
    ProgramError,
    ProgramRunner,
    make_controller,
)
from kroco_ros.core.execution.program import dumps, loads
from kroco_ros.core.instances import SkillInstance

DOWN_Q = np.array([1.0, 0.0, 0.0, 0.0])
K, D, MASS, DT = 1500.0, 200.0, 2.0, 1e-3  # the commanded driver's gains, 1 kHz


class Plant:
    """A tool above a spring surface z = `height` (normal +z, stiffness `k_s`, friction
    `mu`), or in front of a box of `box_mass` resting at x >= `box_x` (pushed along +x)."""

    def __init__(self, height=0.0, k_s=20000.0, mu=0.3, box_x=None, box_mass=1.0, start=0.06):
        self.p = np.array([0.5, 0.0, height + start if box_x is None else 0.02])
        self.v = np.zeros(3)
        self.height, self.k_s, self.mu = height, k_s, mu
        self.box_x, self.box_mass = box_x, box_mass
        self.box0 = box_x
        self.f_env = np.zeros(3)
        self.t = 0.0
        self.rng = np.random.default_rng(0)
        self.bias = np.array([0.2, -0.3, 0.25])

    def measured(self) -> Measured:
        noise = self.rng.normal(0.0, 0.06, 3)
        return Measured(self.t, self.p.copy(), DOWN_Q.copy(), self.f_env + self.bias + noise)

    def _env(self) -> np.ndarray:
        f = np.zeros(3)
        if self.box_x is None:
            pen = self.height - self.p[2]
            if pen > 0:
                fn = self.k_s * pen - 50.0 * min(self.v[2], 0.0)
                f[2] = max(fn, 0.0)
                vl = self.v[:2]
                f[:2] = -self.mu * f[2] * vl / max(np.linalg.norm(vl), 0.005)
            return f
        pen = self.p[0] - self.box_x
        if pen > 0:
            f[0] = -self.k_s * pen
        return f

    def run(self, cmd, n: int = 4) -> None:
        """n physics steps (one sample at 250 Hz) toward the command."""
        for _ in range(n):
            self.f_env = self._env()
            u = K * (cmd.position - self.p) - D * self.v + cmd.force + self.f_env
            self.v = self.v + u / MASS * DT
            self.p = self.p + self.v * DT
            if self.box_x is not None and self.f_env[0] < 0:
                push = -self.f_env[0]
                if push > self.mu * self.box_mass * 9.81:  # it slides (quasi-statically)
                    self.box_x += (push - self.mu * self.box_mass * 9.81) / self.k_s
            self.t += DT


def execute(ctl, plant: Plant, max_s: float = 40.0):
    while ctl.phase not in ('done', 'failed', 'aborted') and plant.t < max_s:
        plant.run(ctl.step(plant.measured()))
    return ctl


def press(force=8.0, height_taught=0.0, **kw) -> SkillInstance:
    return SkillInstance(
        1,
        'press',
        task_position=[0.5, 0.0, height_taught],
        contact_normal=[0.0, 0.0, 1.0],
        force=force,
        hold_s=1.0,
        duration_s=2.0,
        time_limit_s=20.0,
        **kw,
    )


@pytest.mark.parametrize('height', [-0.04, 0.0, 0.03])
def test_a_press_finds_the_moved_surface_and_holds_its_force(height):
    ctl = execute(make_controller(press(8.0)), Plant(height=height, start=0.03 - height))
    assert ctl.phase == 'done', ctl.reason
    held = ctl.phase_forces('skill', settle_s=0.2)
    assert len(held) > 150  # about 1 s at 250 Hz
    assert np.all(np.abs(held - 8.0) < 0.8), (held.min(), held.max())
    assert abs(float(ctl.contact_p[2]) - height) < 0.003


def test_a_press_on_a_stiff_surface_stays_within_its_limit():
    ctl = execute(make_controller(press(12.0)), Plant(k_s=200000.0))
    assert ctl.phase == 'done', ctl.reason
    assert ctl.peak < ExecutionLimits().force_margin * 12.0 + 3.0


def test_a_press_into_nothing_gives_up_after_its_search():
    lim = ExecutionLimits(search_m=0.05)
    ctl = execute(make_controller(press(8.0), lim), Plant(height=-0.2))
    assert ctl.phase == 'failed' and 'no contact' in ctl.reason


def test_a_touch_stops_within_1_n_of_its_threshold():
    inst = SkillInstance(
        2, 'touch', contact_normal=[0, 0, 1], motion_direction=[0, 0, -1], threshold=6.0
    )
    plant = Plant(height=-0.02, start=0.05)
    ctl = execute(make_controller(inst), plant)
    assert ctl.phase == 'done', ctl.reason
    contact = ctl.phase_forces('approach')
    assert abs(max(contact.max(), ctl.phase_forces('retreat').max()) - 6.0) < 1.0


def test_a_slide_keeps_its_normal_force_along_the_taught_path():
    t = np.linspace(0.0, 3.0, 31)
    path = np.c_[0.1 * t / 3.0, np.zeros(31), np.zeros(31)]  # 10 cm along task x
    inst = press(6.0, path=path, path_t=t, motion_direction=[1, 0, 0], distance=0.1)
    inst = SkillInstance(**{**inst.__dict__, 'skill': 'press_and_slide'})
    plant = Plant(height=0.02, start=0.01, mu=0.4)
    ctl = execute(make_controller(inst), plant)
    assert ctl.phase == 'done', ctl.reason
    f = ctl.phase_forces('skill', settle_s=0.3)
    assert np.median(np.abs(f - 6.0) / 6.0) < 0.1 and np.all(np.abs(f - 6.0) < 0.2 * 6.0)
    assert float(plant.p[0] - ctl.contact_p[0]) == pytest.approx(0.1, abs=0.01)


def test_a_push_moves_the_box_by_the_taught_distance_from_where_it_is():
    t = np.linspace(0.0, 2.0, 21)
    path = np.c_[np.zeros(21), np.zeros(21), -0.08 * t / 2.0]  # task z is the normal (-x)
    inst = SkillInstance(
        3,
        'push',
        task_orientation=[0.0, -math.sqrt(0.5), 0.0, math.sqrt(0.5)],  # z along -x
        contact_normal=[-1, 0, 0],
        motion_direction=[1, 0, 0],
        force=3.0,
        distance=0.08,
        path=path,
        path_t=t,
        time_limit_s=20.0,
    )
    plant = Plant(box_x=0.55, mu=0.3, box_mass=1.0)  # 3 cm further than taught
    ctl = execute(make_controller(inst), plant)
    assert ctl.phase == 'done', ctl.reason
    assert plant.box_x - plant.box0 == pytest.approx(0.08, abs=0.01)


def test_an_abort_ends_the_program_at_once():
    prog = Program([Move(np.array([0.5, 0.0, 0.03]), DOWN_Q), press(8.0)])
    runner = ProgramRunner(prog)
    plant = Plant(start=0.05)
    while plant.t < 4.0 and not runner.ended:
        plant.run(runner.step(plant.measured()))
    assert not runner.ended and runner.index == 1  # pressing
    runner.abort('stop button')
    cmd = runner.step(plant.measured())
    assert runner.outcome == 'aborted' and 'stop button' in runner.reason
    assert not cmd.force.any() and np.allclose(cmd.position, plant.p)


def test_a_program_runs_its_moves_and_skills_in_order():
    prog = Program([Move(np.array([0.5, 0.0, 0.03]), DOWN_Q), press(5.0)])
    runner = ProgramRunner(prog)
    plant = Plant(height=-0.01, start=0.08)
    while plant.t < 30.0 and not runner.ended:
        plant.run(runner.step(plant.measured()))
    assert runner.outcome == 'done', runner.reason
    assert [r.kind for r in runner.results] == ['move', 'press']


def test_a_program_round_trips_and_a_bad_field_names_its_line():
    prog = Program([Move(np.array([0.5, 0.0, 0.03]), DOWN_Q, 0.05), press(5.0)], scene={})
    text = dumps(prog)
    back = loads(text)
    assert back.steps[1] == prog.steps[1] and np.array_equal(back.steps[0].position, [0.5, 0, 0.03])
    bad = text.replace('force: 5.0', "force: 'hard'")
    line = next(k + 1 for k, s in enumerate(bad.splitlines()) if s.startswith('- skill'))
    with pytest.raises(ProgramError, match=rf'line {line}: step 2: skill: force must be'):
        loads(bad)
    with pytest.raises(ProgramError, match=r'step 1: move\.speed'):
        loads(text.replace('speed: 0.05', 'speed: -1'))


def test_a_program_from_a_session_keeps_the_taught_free_path_round_the_object():
    from kroco_ros.core.execution import Gripper, program_from_session
    from kroco_ros.core.samples import Samples

    # Back 10 cm, down 8 cm, forward to the contact 1 cm before the box's face, push 5 cm.
    legs = [[0.5, 0, 0.1], [0.4, 0, 0.1], [0.4, 0, 0.02], [0.49, 0, 0.02], [0.54, 0, 0.02]]
    p = np.concatenate([np.linspace(a, b, 50, endpoint=False) for a, b in itertools.pairwise(legs)])
    n = len(p)
    window = Samples(
        np.arange(n) / 50.0,
        p,
        np.tile(DOWN_Q, (n, 1)),
        np.zeros((n, 3)),
        np.zeros((n, 3)),
        np.full(n, 0.2),
        np.full(n, -1, dtype=np.int8),
    )
    inst = SkillInstance(1, 'push', task_position=p[150], contact_normal=[-1, 0, 0])
    prog = program_from_session([(inst, window)])
    moves = [s.position for s in prog.steps if isinstance(s, Move)]
    assert isinstance(prog.steps[-2], Gripper) and prog.steps[-1] is inst
    # The corners are kept (within 5 mm), the approach ends 6 cm before the contact.
    for corner in legs[1:3]:
        assert min(np.linalg.norm(m - corner) for m in moves) < 0.005
    assert np.allclose(moves[-1], [0.43, 0.0, 0.02])
    assert all(m[0] <= 0.5 for m in moves[1:])  # never through the box


def test_a_free_move_that_hits_something_fails():
    prog = Program([Move(np.array([0.5, 0.0, -0.05]), DOWN_Q), press(5.0)])
    runner = ProgramRunner(prog)
    plant = Plant(height=0.0, start=0.03)
    while plant.t < 10.0 and not runner.ended:
        plant.run(runner.step(plant.measured()))
    assert runner.outcome == 'failed' and 'in a free move' in runner.reason
    assert plant.p[2] > -0.002  # stopped within 2 mm of the surface, not 5 cm into it
