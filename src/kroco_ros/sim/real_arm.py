"""Publishing the simulated arm the way real drivers do (driver parameter
`sensor_style: real_arm`, profile `sim`): the wrench in a wrist sensor's own frame with
its bias and white noise, the pose at a lower rate with stamps of its own, the gripper as
the fingers' `sensor_msgs/JointState` at 20 Hz without effort (as franka_gripper).
Recognition must give the same labels as from the clean stream (tests/test_real_arms.py).

The sensor's bias is a constant offset in its own frame, which the base frame sees turn
with the tool; the tool's weight is not added here (the simulated wrench is already
compensated, as the contract says): payload compensation is core.conditioning's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kroco_ros.core.stream import JoinParams, base_to_sensor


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
        )

    def wrench(self, force, torque, orientation) -> tuple[np.ndarray, np.ndarray]:
        """The sensor's reading of a base-frame wrench at the TCP."""
        f, m = base_to_sensor(force, torque, orientation, self.join)
        noise = self._rng.normal(size=6)
        f = np.add(f, self.force_bias) + self.force_noise * noise[:3]
        m = np.add(m, self.torque_bias) + self.torque_noise * noise[3:]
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
