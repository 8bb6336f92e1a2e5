"""kroco-teleop: a person tilts the ball-in-box by a joystick or a haptic device's bridge.

Subscribes to `joy` (sensor_msgs/Joy: what the `joy` package's joy_node publishes for a
gamepad, spacenav_node for a 3D mouse, and what a haptic device's ROS driver or a small
bridge of its own publishes for its axes and buttons); publishes
`joint_velocity_commands` (std_msgs/Float64MultiArray, one velocity per arm joint, as
kroco-policy does and the driver executes) at `rate_hz`: each configured axis drives one
joint (core/teleop.py), by default the left stick panda_joint6 and panda_joint7, the
strategy joints of the ball-in-box. The teacher feels the box through
`conditioned_wrench` (kroco-conditioner, docs/policy.md) meanwhile.

Safety: with no `joy` message for `input_timeout_s` (0.15 s), or the deadman button
(`deadman_button`, -1 none) not held, it commands zero, once, and then stays silent until
the input returns, so that it never holds the arm against another commander (a policy)
while nobody teleoperates. Velocities are clipped to `velocity_limit`; the driver
applies its own velocity, acceleration and range limits on top. At the end it commands
zero and reports what it published, through `<node>.report` (nodes/runner.py).

Its parameters are here rather than in nodes/params.py: that file is at its size limit,
and `kroco launch` does not start this node (a person does, beside a graph).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from rclpy.node import Node
from sensor_msgs.msg import Joy
from std_msgs.msg import Float64MultiArray

from kroco_ros.core.parameters import Allowed, Integer, Items, Number, check_fields
from kroco_ros.core.teleop import Teleop, TeleopMapping
from kroco_ros.messages.topics import JOINT_VELOCITY_COMMANDS
from kroco_ros.nodes.params import declare
from kroco_ros.nodes.runner import report_logger, run_node
from kroco_ros.nodes.warn import WarningLimiter

#: The topic a device's bridge publishes (remap it: `-r joy:=spacenav/joy`).
JOY = 'joy'


@dataclass(frozen=True)
class TeleopParams:
    """kroco-teleop (nodes/teleop.py); the mapping's fields as core/teleop.py TeleopMapping."""

    axes: tuple[int, ...] = (1, 0)  # Joy axes, one per driven joint
    joints: tuple[int, ...] = (5, 6)  # the arm joints they drive (panda_joint6, panda_joint7)
    scale: tuple[float, ...] = (0.5, 0.5)  # [rad/s] at full deflection; negative flips
    deadzone: float = 0.05  # |axis| below this is 0
    velocity_limit: float = 0.8  # [rad/s]
    deadman_button: int = -1  # a Joy button to hold while teleoperating; -1: none
    input_timeout_s: float = 0.15  # no joy message for this long: zero [s]
    rate_hz: float = 100.0  # how often the command is published while someone teleoperates

    ALLOWED: ClassVar[dict[str, Allowed]] = {
        'axes': Items(Integer(0, 63), 1, 7),
        'joints': Items(Integer(0, 6), 1, 7),
        'scale': Items(Number(lo=-10, hi=10), 1, 7),
        'deadzone': Number(lo=0, below=1),
        'velocity_limit': Number(above=0, hi=10),
        'deadman_button': Integer(-1, 63),
        'input_timeout_s': Number(lo=0.01, hi=10),
        'rate_hz': Number(lo=1, hi=1000),
    }

    def __post_init__(self) -> None:
        check_fields(self)

    def mapping(self) -> TeleopMapping:
        return TeleopMapping(
            axes=self.axes,
            joints=self.joints,
            scale=self.scale,
            deadzone=self.deadzone,
            velocity_limit=self.velocity_limit,
            deadman_button=self.deadman_button,
            timeout_s=self.input_timeout_s,
        )


class TeleopNode(Node):
    def __init__(self, **kwargs):
        super().__init__('kroco_teleop', **kwargs)
        params = declare(self, TeleopParams)
        self.teleop = Teleop(params.mapping())  # ValueError: axes, joints, scale disagree
        self.limiter = WarningLimiter(self.get_logger())
        self.joys = self.commands = self.stops = 0
        self._moving = False  # the last command published was a person's
        self.pub = self.create_publisher(Float64MultiArray, JOINT_VELOCITY_COMMANDS, 10)
        self.create_subscription(Joy, JOY, self._on_joy, 10)
        self.create_timer(1.0 / params.rate_hz, self._tick)
        m = params.mapping()
        deadman = f'deadman button {m.deadman_button}' if m.deadman_button >= 0 else 'no deadman'
        self.get_logger().info(
            f'{JOY} axes {list(m.axes)} -> joints {list(m.joints)} at {list(m.scale)} rad/s '
            f'full scale, within {m.velocity_limit:g} rad/s; {deadman}; zero after '
            f'{m.timeout_s:g} s without input'
        )

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_joy(self, msg: Joy) -> None:
        self.joys += 1
        self.feed(list(msg.axes), list(msg.buttons))

    def feed(self, axes, buttons=()) -> None:
        """An input now (a Joy message's, or a key's: cli/teleop.py), acted on at once."""
        self.teleop.input(self._now(), axes, buttons)
        self._tick()

    def _tick(self) -> None:
        v = self.teleop.command(self._now())
        if self.teleop.live:
            self._publish(v)
            self._moving = True
        elif self._moving:  # just gone stale or let go: zero once, then silence
            self._publish(v)
            self._moving = False
            self.stops += 1
            self.limiter.warn('stop', f'{self.teleop.reason}: commanding zero')

    def _publish(self, v) -> None:
        msg = Float64MultiArray()
        msg.data = [float(x) for x in v]
        self.pub.publish(msg)
        self.commands += 1

    def close(self) -> None:
        if self._moving and self.context.ok():  # after Ctrl-C the driver's timeout stops it
            self._publish([0.0] * self.teleop.mapping.n_joints)
        report_logger(self).info(
            f'{self.joys} joy messages, {self.commands} joint velocity commands published, '
            f'stopped {self.stops} times for lack of input or the deadman'
        )


def main(args=None) -> None:
    run_node('kroco-teleop', TeleopNode, args=args)


if __name__ == '__main__':
    main()
