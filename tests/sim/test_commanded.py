"""The commanded scene (sim/teaching/commanded.py, the driver's teacher none) without ROS:
every environment the driver allows builds with the tool clear of it at the start, the
allowed tools are sim/tools.yaml's, a target moment turns the tool, and the ball-in-box
tilt (sim/ballbox/tilt.py) stops at the range limit."""

from __future__ import annotations

import numpy as np
import pytest

from kroco_ros.core.commanding import CommandLimits, CommandMailbox
from kroco_ros.core.geometry import axis_angle_quat, quat_mul, rotvec_between
from kroco_ros.nodes.params import COMMANDED_ENVIRONMENTS, TOOLS
from kroco_ros.sim.ballbox.scene import BallBox
from kroco_ros.sim.ballbox.spec import load_spec
from kroco_ros.sim.ballbox.tilt import tilt_velocity
from kroco_ros.sim.teaching.commanded import CommandedSession
from kroco_ros.sim.teaching.scenes import load_scenes
from kroco_ros.sim.tools import load_tools


def test_the_allowed_tools_and_environments_are_the_simulators():
    assert set(TOOLS) == set(load_tools())
    assert set(COMMANDED_ENVIRONMENTS) <= set(load_scenes()['environments'])


@pytest.mark.parametrize('environment', COMMANDED_ENVIRONMENTS)
def test_each_environment_builds_with_the_tool_clear_of_it(environment):
    s = CommandedSession(CommandMailbox(CommandLimits()), environment, 'bar', rate_hz=250.0)
    try:
        for _ in range(25):  # 0.1 s
            sample, annotation = s.step()
        assert annotation is None
        assert np.linalg.norm(sample.force) < 1.5, 'no contact: bias and noise only'
        assert np.linalg.norm(sample.position[:2] - [0.5, 0.0]) < 0.002
    finally:
        s.close()


def test_a_target_moment_turns_the_free_tool_against_its_spring():
    box = CommandMailbox(CommandLimits())
    s = CommandedSession(box)
    try:
        sample, _ = s.step()
        box.offer_target(sample.position, sample.orientation)
        for _ in range(100):  # 0.4 s of 2 Nm about z, the wrench sent every 20 ms
            if s.k % 5 == 0:
                box.offer_wrench((0.0, 0.0, 0.0), (0.0, 0.0, 2.0))
            turned, _ = s.step()
        v = rotvec_between(sample.orientation, turned.orientation)
        # The spring (40 Nm/rad) balances 2 Nm at 0.05 rad, about +z.
        assert v[2] == pytest.approx(2.0 / 40.0, rel=0.15), v
    finally:
        s.close()


def test_the_tilt_stops_at_the_range_limit():
    spec = load_spec()
    sim = BallBox(spec, spec.start_xy([0.0, 0.0]), noise=False)
    try:
        sample = sim.read()
        # 0.8 rad about the hand's z (panda_joint7 alone), beyond its 0.45 rad range.
        goal = quat_mul(sample.orientation, axis_angle_quat(np.array([0.0, 0.0, 1.0]), 0.8))
        for _ in range(240):  # 2 s
            sample = sim.step(tilt_velocity(sim, goal, sample.orientation, sample.joint_position))
        dq = sample.joint_position - np.array(spec.home)
        assert abs(dq[6]) == pytest.approx(spec.joint_range, abs=0.01)
        assert np.max(np.abs(sample.command)) < 1e-4, 'at the edge it stands still'
    finally:
        sim.close()
