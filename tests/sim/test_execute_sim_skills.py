"""The insert, contour, turn and hand-over controllers in the simulator, one short run
each on a scene changed from where it was taught, judged from the simulator's ground
truth (bench/execute_criteria.py's criteria, sim/teaching/execute.py's runs)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from kroco_ros.sim.teaching.execute import SceneChange, replay, run_program, teach
from kroco_ros.sim.teaching.execute_plans import Person

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'bench'))
from execute_criteria import judge, replay_person


def test_an_insert_finds_the_hole_moved_beside_the_peg_and_reaches_its_depth():
    inst, samples, program = teach('insert', 'peg_hole', 'cylinder', seed=1001)
    assert not inst.unknown and inst.distance > 0.025
    change = SceneChange((0.014, -0.028, -0.01), yaw_deg=-7.1)  # 2.8 cm off the peg
    run = run_program(program, 'peg_hole', 'cylinder', change, seed=1001, max_s=40.0)
    assert run.runner.outcome == 'done', run.runner.reason
    assert judge('insert', inst, run, samples)
    assert run.peak_force < 35.0
    base = replay(samples, 'peg_hole', 'cylinder', change, seed=0)
    assert not judge('insert', inst, base, samples, replayed=True)


def test_a_contour_follows_a_moved_box_round_its_corner_within_3_mm():
    inst, samples, program = teach('contour', 'box_edges', 'cylinder', seed=1007)
    change = SceneChange((-0.001, -0.007, 0.0), yaw_deg=1.7, friction=0.32)
    run = run_program(program, 'box_edges', 'cylinder', change, seed=1007, max_s=40.0)
    assert run.runner.outcome == 'done', run.runner.reason
    assert judge('contour', inst, run, samples)


def test_a_turn_grasps_a_valve_moved_off_the_fingers_and_turns_it_by_its_angle():
    inst, samples, program = teach('turn', 'valve', 'gripper', seed=1005)
    change = SceneChange((-0.035, 0.01, 0.0), yaw_deg=6.0)
    run = run_program(program, 'valve', 'gripper', change, seed=1005, max_s=60.0)
    assert run.runner.outcome == 'done', run.runner.reason
    (ctl,) = [r.controller for r in run.runner.results if r.kind == 'turn']
    assert ctl.tries >= 1  # the handle was not where it was taught
    assert judge('turn', inst, run, samples)


def test_a_hand_over_opens_for_a_pull_and_not_for_a_touch():
    inst, samples, program = teach('hand_over', 'person', 'cylinder', seed=2)
    d = inst.motion_direction
    pull = Person(d, 1.5 * inst.threshold, 0.2, None, 1.0, inst.threshold, d)
    run = run_program(program, 'person', 'cylinder', None, seed=2, max_s=25.0, person=pull)
    assert run.runner.outcome == 'done', run.runner.reason
    assert judge('hand_over', inst, run, samples, pull, True)
    assert 0.0 <= pull.released - pull.crossed <= 0.5
    touch = Person(d, 0.5 * inst.threshold, 0.2, None, 1.0, inst.threshold, d)
    run = run_program(program, 'person', 'cylinder', None, seed=2, max_s=25.0, person=touch)
    assert touch.released is None and run.runner.outcome == 'failed'
    assert 'time limit' in run.runner.reason
    # The replay opens when the teacher did, pulled or not.
    base_person = replay_person(touch)
    replay(samples, 'person', 'cylinder', None, seed=2, person=base_person)
    assert base_person.released is not None
    assert np.isfinite(inst.threshold)
