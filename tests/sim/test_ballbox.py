"""The ball-in-box scene: the wrist sensor feels box and ball, the teacher gets the ball out."""

import numpy as np

from kroco_ros.sim.ballbox.scene import BallBox
from kroco_ros.sim.ballbox.spec import load_spec
from kroco_ros.sim.ballbox.teacher import demonstrate


def test_sensor_feels_box_and_ball_weight_and_where_the_ball_is():
    spec = load_spec()
    readings = []
    for xy in ([0.0, 0.0], spec.start_xy([0.8, 0.8])):
        sim = BallBox(spec, xy, noise=False)
        try:
            readings.append(sim.read())
        finally:
            sim.close()
    weight = (spec.box_mass + spec.ball_mass) * 9.81
    assert abs(readings[0].force[2] + weight) < 0.01
    # The box hangs 0.22 m off the sensor: its weight's moment dominates; the ball moves it.
    assert abs(readings[0].torque[1] + weight * spec.mount) < 0.01
    assert abs(readings[1].torque[0] - readings[0].torque[0]) > 0.05


def test_teacher_gets_the_ball_out_with_only_the_strategy_joints():
    spec = load_spec()
    r = demonstrate(spec, spec.start_xy(spec.trained_starts[0]), seed=3)
    assert r.success and r.time_out < 10.0
    others = [j for j in range(7) if j not in spec.strategy_joints]
    assert np.all(r.command[:, others] == 0)
    assert np.ptp(r.joint_position[:, others], axis=0).max() < 1e-3


def test_the_graphs_tare_is_the_in_process_runs_tare():
    """kroco launch --policy tares the simulated sensor as `run` does (cli/launch.py):
    the same scene and seed give the same reading, bias included."""
    from kroco_ros.sim.ballbox.runs import run, tare_reading

    spec = load_spec()
    start = spec.start_xy([0.3, -0.5])
    r = run(spec, start, lambda s: np.zeros(7), seed=5, time_cap=0.0)
    tare = tare_reading(spec, start, seed=5)
    np.testing.assert_array_equal(tare, r.tare)
    assert abs(tare[2] + spec.box_mass * 9.81) < 1.5, 'the empty box weighs, plus the bias'
