"""The `walls` ball-in-box task (issue 24 item 1): the hole moves between scenes, the
teacher acts on the felt wrench alone, the open-loop baseline senses nothing."""

import dataclasses

import numpy as np

from kroco_ros.sim.ballbox import walls
from kroco_ros.sim.ballbox.evaluation import conditioning_of
from kroco_ros.sim.ballbox.scene import BallBox
from kroco_ros.sim.ballbox.spec import load_spec
from kroco_ros.sim.ballbox.teacher import felt_ball
from kroco_ros.sim.ballbox.trials import OpenLoop, scene_run, teacher


def test_the_hole_moves_between_scenes_and_the_resting_ball_is_felt():
    spec = load_spec()
    for w in (0, 1):
        s = walls.scene(spec, w)
        # In line with the hole the ball rolls down the ramp into the hole (or out of it):
        # further than a wall would let it, and through that wall, not the next one.
        sim = BallBox(s, walls.start_xy(s, 0.0, -0.5), noise=False)
        try:
            r = sim.read()
        finally:
            sim.close()
        assert r.ball[:2] @ walls.hole_direction(s) > s.free_half[0] + 0.003
        assert abs(r.ball[:2] @ walls.hole_direction(walls.scene(spec, w + 1))) < 0.02
    # Beside the hole it rests against the hole's wall, and the conditioned wrench says where.
    s = walls.scene(spec, 3)
    sim = BallBox(s, walls.start_xy(s, 0.6, 0.5), noise=False)
    try:
        stream = conditioning_of(s).stream(None, sim.read().orientation)
        for _ in range(60):  # the low-pass settles
            r = sim.step(np.zeros(7))
            pose = np.concatenate([r.position, r.orientation])
            c = stream(r.t, np.concatenate([r.force, r.torque]), pose)
    finally:
        sim.close()
    assert not r.out and abs(r.ball[:2] @ walls.hole_direction(s) - s.free_half[0]) < 0.003
    felt = felt_ball(c, pose, s)
    assert felt is not None and np.linalg.norm(felt - r.ball[:2]) < 0.01


def test_the_teacher_never_reads_the_balls_position():
    spec = walls.scene(load_spec(), 2)
    scene = (2, -0.6, 0.0)

    class Hidden:
        """The teacher given samples whose ball position is NaN."""

        def __init__(self, inner):
            self.inner = inner

        def start(self, tare, orientation):
            self.inner.start(tare, orientation)

        def __call__(self, sample):
            return self.inner(dataclasses.replace(sample, ball=np.full(3, np.nan)))

    seen = scene_run(spec, scene, teacher(spec, 5), seed=5, time_cap=4.0)
    hidden = scene_run(spec, scene, Hidden(teacher(spec, 5)), seed=5, time_cap=4.0)
    assert seen.success and hidden.success and seen.time_out < 2.0
    assert np.array_equal(seen.command, hidden.command)


def test_the_open_loop_baseline_senses_nothing():
    spec = walls.scene(load_spec(), 0)
    ctrl = OpenLoop(spec, [(0.2, -0.1, 0.5), (-0.3, 0.3, 1.0)])
    sim = BallBox(spec, walls.start_xy(spec, 0.6, 0.0), noise=False)
    try:
        a = sim.read()
    finally:
        sim.close()
    b = dataclasses.replace(
        a, force=a.force + 3.0, torque=-a.torque, ball=np.full(3, np.nan), t=a.t + 0.2
    )
    assert np.array_equal(ctrl(a), ctrl(b))  # same time into the same waypoint: same command
    later = dataclasses.replace(a, t=0.7)
    assert ctrl(later)[5] < 0 < ctrl(a)[5]  # the second waypoint, by time alone
