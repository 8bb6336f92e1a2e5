"""Teleoperation: a person's device (a joystick, a haptic device's buttons and axes, the
keys of a terminal) mapped to joint velocity commands, with a deadman and a timeout.

The force policy's teacher (force-domain LfD paper, Sec. 2) tilts the box by hand through
a haptic device and feels the conditioned wrench; in the ball-in-box scene the tilts are
joint velocities of the strategy joints (panda_joint6, panda_joint7), so an input axis
drives a joint: velocity = scale * axis (after a dead zone), clipped to the velocity
limit. Two rules keep a person's arm safe when the person or the device goes away:
- no input for `timeout_s` (a device unplugged, a bridge that died, a key let go):
  zero velocity;
- a deadman button, if one is configured: zero unless it is held.
Pure: the node (nodes/teleop.py) feeds it `sensor_msgs/Joy`'s axes and buttons with the
time they came, and asks it for the command on its own clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TeleopMapping:
    """Which input axis drives which joint, how fast, and the two safety rules."""

    axes: tuple[int, ...] = (1, 0)  # Joy axes (a gamepad's left stick: up/down, left/right)
    joints: tuple[int, ...] = (5, 6)  # the arm joints they drive (panda_joint6, panda_joint7)
    scale: tuple[float, ...] = (0.5, 0.5)  # [rad/s] at full deflection; negative flips
    n_joints: int = 7
    deadzone: float = 0.05  # |axis| below this counts as 0 (a stick's rest is not exact)
    velocity_limit: float = 0.8  # [rad/s] every joint, whatever the scale
    deadman_button: int = -1  # a Joy button that must be held; -1: none
    timeout_s: float = 0.15  # no input for this long: zero

    def __post_init__(self) -> None:
        if not (len(self.axes) == len(self.joints) == len(self.scale)) or not self.axes:
            raise ValueError('axes, joints and scale: one entry per driven joint, at least one')
        if any(not 0 <= j < self.n_joints for j in self.joints):
            raise ValueError(f'joints: indices of the arm joints, 0..{self.n_joints - 1}')
        if any(a < 0 for a in self.axes):
            raise ValueError('axes: indices of Joy axes, 0 or more')
        if not (0 <= self.deadzone < 1 and self.velocity_limit > 0 and self.timeout_s > 0):
            raise ValueError('deadzone in [0, 1), velocity_limit and timeout_s above 0')


class Teleop:
    """The latest input and the command it gives now (zero when it is stale or not
    enabled, and why in `reason`)."""

    def __init__(self, mapping: TeleopMapping):
        self.mapping = mapping
        self._axes: tuple[float, ...] = ()
        self._buttons: tuple[int, ...] = ()
        self._at: float | None = None
        self.reason = 'no input yet'

    def input(self, now_s: float, axes, buttons=()) -> None:
        """A Joy message's axes and buttons, received at `now_s` (the node's clock)."""
        self._axes = tuple(float(a) for a in axes)
        self._buttons = tuple(int(b) for b in buttons)
        self._at = now_s

    def command(self, now_s: float) -> list[float]:
        """(n_joints,) joint velocities [rad/s] for now."""
        m = self.mapping
        out = [0.0] * m.n_joints
        if self._at is None:
            self.reason = 'no input yet'
            return out
        if now_s - self._at > m.timeout_s:
            self.reason = f'no input for {m.timeout_s:g} s'
            return out
        b = m.deadman_button
        if b >= 0 and not (b < len(self._buttons) and self._buttons[b]):
            self.reason = f'deadman button {b} not held'
            return out
        self.reason = ''
        for axis, joint, scale in zip(m.axes, m.joints, m.scale):
            a = self._axes[axis] if axis < len(self._axes) else 0.0
            if not math.isfinite(a) or abs(a) < m.deadzone:
                continue
            v = scale * max(-1.0, min(1.0, a))
            out[joint] = max(-m.velocity_limit, min(m.velocity_limit, v))
        return out

    @property
    def live(self) -> bool:
        """Whether the last command was a person's (not zero for a reason)."""
        return not self.reason


#: Keys of a terminal as Joy axes (`kroco teleop --keys`): each press deflects one axis
#: fully for `KEY_HOLD_S`. Arrows and WASD: up/down the first axis of the mapping, left/
#: right the second; anything else (space) lets go at once.
KEYS = {
    '\x1b[A': (0, 1.0),
    'w': (0, 1.0),
    '\x1b[B': (0, -1.0),
    's': (0, -1.0),
    '\x1b[D': (1, 1.0),
    'a': (1, 1.0),
    '\x1b[C': (1, -1.0),
    'd': (1, -1.0),
}
#: A terminal repeats a held key only after about half a second, then some 30 times a
#: second: a press holds its deflection this long, so holding a key moves smoothly.
KEY_HOLD_S = 0.6


def key_axes(key: str, mapping: TeleopMapping) -> list[float] | None:
    """The Joy axes a key stands for (a list as long as the mapping needs), or None for a
    key that lets go."""
    found = KEYS.get(key.lower() if len(key) == 1 else key)
    if found is None:
        return None
    which, value = found
    axes = [0.0] * (max(mapping.axes) + 1)
    if which < len(mapping.axes):
        axes[mapping.axes[which]] = value
    return axes
