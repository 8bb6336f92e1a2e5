"""Publishing the simulated arm the way real drivers do (driver parameter
`sensor_style: real_arm`, profile `sim`): the wrench in a wrist sensor's own frame with
its bias and white noise, the pose at a lower rate with stamps of its own, the gripper as
the fingers' `sensor_msgs/JointState` at 20 Hz without effort (as franka_gripper).
Recognition must give the same labels as from the clean stream (tests/processes/test_real_arms.py).

The sensor's bias is a constant offset in its own frame, which the base frame sees turn
with the tool; the tool's weight is not added here (the simulated wrench is already
compensated, as the contract says): payload compensation is core.conditioning's. The
simulated moment is about the wrist sensor point, so the sensor here measures about its
own origin and the profile's `moment_point` is that origin: the join gives back the
simulator's moment, the convention the default model was trained on.

`JointTorqueEstimate` is the other wrench a Franka offers: libfranka's external wrench
estimated from the joint torques (`external_wrench_in_base_frame`), which holds every
external load on the arm, the teacher's guiding hand included (bench/bench_franka_estimate.py
measures what that does to recognition, docs/real_arms.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kroco_ros.core.recognition.frames import base_to_sensor
from kroco_ros.core.recognition.join import JoinParams


@dataclass(frozen=True)
class RealArmStyle:
    pose_every: int = 2  # a pose every this many wrench samples
    pose_offset_s: float = 0.0007  # its stamps lag the wrench's by this
    gripper_rate_hz: float = 20.0
    joints: tuple[str, str] = ('panda_finger_joint1', 'panda_finger_joint2')
    open_width: float = 0.08  # [m] both fingers, as FINGER_MAX_OPENING
    # A sensor on the flange, 0.1034 m behind the TCP, turned 45 degrees about z.
    sensor_position: tuple[float, float, float] = (0.0, 0.0, -0.1034)
    sensor_orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.3826834, 0.9238795)
    force_noise: float = 0.05  # [N] white noise, standard deviation (a wrist F/T sensor)
    torque_noise: float = 0.003  # [Nm]
    force_bias: tuple[float, float, float] = (0.15, -0.1, 0.1)  # [N] in the sensor frame
    torque_bias: tuple[float, float, float] = (0.005, 0.0, -0.005)  # [Nm]
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, '_rng', np.random.default_rng(self.seed))

    @property
    def join(self) -> JoinParams:
        """How the segmenter must be told this sensor is mounted (profile sim)."""
        return JoinParams(
            wrench_frame='sensor',
            sensor_position=self.sensor_position,
            sensor_orientation=self.sensor_orientation,
            moment_point=self.sensor_position,
        )

    def wrench(self, force, torque, orientation) -> tuple[np.ndarray, np.ndarray]:
        """The sensor's reading of a base-frame wrench about the sensor point."""
        f_s, m_s = base_to_sensor(force, torque, orientation, self.join)
        noise = self._rng.normal(size=6)
        f = np.add(f_s, self.force_bias) + self.force_noise * noise[:3]
        m = np.add(m_s, self.torque_bias) + self.torque_noise * noise[3:]
        return f, m

    def pose_due(self, k: int) -> bool:
        return k % self.pose_every == 0

    def pose_stamp(self, stamp_ns: int) -> int:
        return stamp_ns + round(self.pose_offset_s * 1e9)

    def gripper_due(self, stamp_ns: int, last_ns: int | None) -> bool:
        return last_ns is None or stamp_ns - last_ns >= 1e9 / self.gripper_rate_hz - 1e3

    def finger_positions(self, width: float) -> list[float]:
        """Each finger's position for a normalised width (0 open .. 1 closed)."""
        opening = (1.0 - float(width)) * self.open_width
        return [opening / 2, opening / 2]


@dataclass(frozen=True)
class JointTorqueEstimate:
    """franka_robot_state_broadcaster's `external_wrench_in_base_frame` in the simulator:
    libfranka's O_F_ext_hat_K, estimated from the joint torques, so it holds every
    external wrench on the arm, not only the contacts.

    In kinesthetic teaching the arm is gravity-compensated and the teacher's hand moves
    it: the hand's wrench on the arm is what the simulated impedance spring applies
    toward the teacher's targets (`Panda.command_wrench`), and it is in the estimate
    beside the contact. Both are summed about the stiffness frame K (the TCP by default),
    in the base frame, with the contract's sign (the wrench on the robot; the real
    driver's is flipped, profile franka's `wrench_sign: -1.0`), plus white noise of the
    estimate (0.3-1 N, SIM_NOTES). Model errors and joint friction are not modelled.
    """

    hand: bool = True  # the teacher's guiding hand in it (False: the contacts only)
    force_noise: float = 0.5  # [N] white noise, standard deviation per axis
    torque_noise: float = 0.05  # [Nm]

    def wrench(self, robot, force, torque, rng) -> tuple[np.ndarray, np.ndarray]:
        """The estimate now, from the simulated contact wrench (`force`, `torque` about
        the sensor point, base frame, as `Demonstration.step` gives them): (force, moment
        about the TCP), base frame."""
        f = np.asarray(force, dtype=float)
        lever = robot.to_base(robot.sensor_pos_w - robot.tcp_pos_w)  # TCP -> sensor point
        m = np.asarray(torque, dtype=float) + np.cross(lever, f)  # about the TCP
        if self.hand:
            f = f + robot.command_wrench[:3]
            m = m + robot.command_wrench[3:]
        noise = rng.normal(size=6)
        return f + self.force_noise * noise[:3], m + self.torque_noise * noise[3:]
