"""The moment reference point (issue 13): the default model was trained with moments about
the wrist flange (the simulated sensor point), the real drivers give them about the TCP
(UR, franka's stiffness frame K) or about a sensor's origin; `moment_point` moves them to
the model's point. And franka's joint-torque estimate in the simulator holds the
teacher's guiding hand (sim/teaching/real_arm.py JointTorqueEstimate)."""

from __future__ import annotations

import numpy as np
import pytest

from kroco_ros.core.conditioning import PARAMETERS as CONDITIONING
from kroco_ros.core.conditioning import conditioning_params
from kroco_ros.core.geometry import rotate
from kroco_ros.core.recognition.frames import base_to_sensor, sensor_to_base
from kroco_ros.core.recognition.join import JoinParams
from kroco_ros.messages.sensors import PARAMETERS, SensorConfig, load_profile, profile_path

FLANGE = (0.0, 0.0, -0.1034)  # behind a Franka Hand's TCP


def _quat(rng):
    q = rng.normal(size=4)
    return tuple(q / np.linalg.norm(q))


def test_a_force_through_the_tcp_has_its_lever_moment_about_the_flange():
    # The TCP 0.1034 m below the flange (tool pointing down: identity here, z down the
    # tool); a sideways force at the TCP turns the flange about y.
    join = JoinParams(moment_point=FLANGE)
    f, m = sensor_to_base((2.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), join)
    np.testing.assert_allclose(f, (2.0, 0.0, 0.0))
    np.testing.assert_allclose(m, (0.0, 2.0 * 0.1034, 0.0), atol=1e-12)
    # a force along the tool axis has no lever
    _, m = sensor_to_base((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), join)
    np.testing.assert_allclose(m, 0.0, atol=1e-12)


def test_moments_at_the_flange_whatever_the_orientation_and_mounting():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q_pose, q_sensor = _quat(rng), _quat(rng)
        p_sensor, point = tuple(rng.normal(0, 0.1, 3)), tuple(rng.normal(0, 0.1, 3))
        f, m = rng.normal(0, 5, 3), rng.normal(0, 0.5, 3)
        join = JoinParams(
            wrench_frame='sensor',
            sensor_position=p_sensor,
            sensor_orientation=q_sensor,
            moment_point=point,
        )
        got_f, got_m = sensor_to_base(f, m, q_pose, join)
        # by hand: the sensor's moment rotated, plus the lever from the point to the sensor
        R_f = rotate(q_pose, rotate(q_sensor, f))
        R_m = rotate(q_pose, rotate(q_sensor, m))
        lever = rotate(q_pose, p_sensor) - rotate(q_pose, point)
        np.testing.assert_allclose(got_f, R_f, atol=1e-12)
        np.testing.assert_allclose(got_m, R_m + np.cross(lever, R_f), atol=1e-12)
        # and the simulated sensor is its exact inverse
        back_f, back_m = base_to_sensor(got_f, got_m, q_pose, join)
        np.testing.assert_allclose(back_f, f, atol=1e-12)
        np.testing.assert_allclose(back_m, m, atol=1e-12)


def test_the_default_keeps_moments_at_the_tcp():
    assert PARAMETERS['moment_point'] == [0.0, 0.0, 0.0]
    join = SensorConfig.from_parameters({}).join
    _, m = sensor_to_base((1.0, 2.0, 3.0), (0.1, 0.2, 0.3), (0.0, 0.0, 0.0, 1.0), join)
    np.testing.assert_allclose(m, (0.1, 0.2, 0.3))


def _profile(name):
    return load_profile(profile_path(name))


@pytest.mark.parametrize('name', ['franka', 'franka_ft', 'sim'])
def test_franka_profiles_give_moments_about_the_flange(name):
    join = SensorConfig.from_parameters(_profile(name)).join
    np.testing.assert_allclose(join.moment_point, FLANGE)
    if join.wrench_frame == 'sensor':
        # the sensor measures about the flange: only rotated, no lever added
        assert join.moment_point == join.sensor_position
        q = (0.0, 0.0, 0.0, 1.0)
        _, m = sensor_to_base((3.0, -1.0, 2.0), (0.0, 0.0, 0.0), q, join)
        np.testing.assert_allclose(m, 0.0, atol=1e-12)


@pytest.mark.parametrize(('name', 'rate'), [('franka', 1000.0), ('ur', 500.0)])
def test_driver_profiles_never_subtract_the_drivers_payload_twice(name, rate):
    values = _profile(name)
    assert values['driver_subtracts_payload'] is True
    assert values['filter_rate_hz'] == rate
    cond = conditioning_params(**{k: v for k, v in values.items() if k in CONDITIONING})
    assert cond.driver_subtracts_payload and not cond.active  # nothing on by default
    assert not _profile('franka_ft')['driver_subtracts_payload']


@pytest.fixture(scope='module')
def press():
    """A simulated press with franka's estimate beside the clean wrench, per sample."""
    from kroco_ros.sim.teaching.real_arm import JointTorqueEstimate
    from kroco_ros.sim.teaching.session import Demonstration

    d = Demonstration('press', (11, 1, 0), rate_hz=250.0, tool='gripper')
    contacts_only = JointTorqueEstimate(hand=False, force_noise=0.0, torque_noise=0.0)
    out = []
    rng = np.random.default_rng(0)
    try:
        while not d.finished:
            s = d.step()
            out.append(
                (
                    s,
                    contacts_only.wrench(d.robot, s.force, s.torque, rng),
                    d.robot.command_wrench.copy(),
                )
            )
        point = (0.0, 0.0, d.robot.sensor_offset - d.robot.tool.tcp_offset)
        span = d.annotation()
    finally:
        d.close()
    return out, point, span


def test_the_estimates_moment_moved_back_is_the_simulated_sensors(press):
    samples, point, _ = press
    join = JoinParams(moment_point=point)
    for s, (f, m), _ in samples[::10]:
        got_f, got_m = sensor_to_base(f, m, s.orientation, join)
        np.testing.assert_allclose(got_f, s.force, atol=1e-9)
        np.testing.assert_allclose(got_m, s.torque, atol=1e-9)


def test_the_guiding_hand_cancels_a_held_press_and_moves_the_arm_in_free_motion(press):
    samples, _, span = press
    t = np.array([s.t for s, _, _ in samples])
    contact = np.array([s.force for s, _, _ in samples])
    hand = np.array([h[:3] for _, _, h in samples])
    pressing = (t > span.start + 0.3) & (t < span.end - 0.3) & (contact[:, 2] > 5.0)
    assert pressing.sum() > 50
    # Held still, the hand pushes down what the table pushes up: their sum, what the
    # joint torques see, is a small part of the press.
    total = np.linalg.norm(contact[pressing] + hand[pressing], axis=1)
    assert np.median(total) < 0.2 * np.median(np.linalg.norm(contact[pressing], axis=1))
    # In free motion the hand accelerates and steers the arm: not zero.
    free = (t < span.start - 0.5) | (t > span.end + 0.5)
    assert np.percentile(np.linalg.norm(hand[free], axis=1), 90) > 0.5
