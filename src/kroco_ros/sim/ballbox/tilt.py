"""Tilting the box to a commanded orientation (the driver's `target_frame` in the
ball-in-box scene, docs/contract.md "Commanding the arm").

The orientation error of the hand (the frame `pose` reports) becomes an angular velocity,
`TILT_GAIN` times the rotation vector to the target, and that the joint velocities of the
strategy joints by a damped least-squares inverse of their angular Jacobian (a turn they
cannot make, about the third axis, is left out). The scene then limits the command as any
joint velocity command (BallBox.step: velocity, acceleration, range), so a target beyond
the range tilts the box to the range's edge and stops there.
"""

from __future__ import annotations

import numpy as np

from kroco_ros.core.geometry import rotvec_between

from ..robot import ARM_JOINTS, FINGER_JOINTS, HAND_LINK
from .scene import BallBox

# [1/s]: 0.16 rad of error ask for the velocity limit (0.8 rad/s); the deceleration this
# asks near the target, 4 rad/s^2 at most, is within the acceleration limit (6 rad/s^2),
# so the box turns onto the target without overshoot.
TILT_GAIN = 5.0
DAMPING = 0.05  # [rad] of the damped least squares: the inverse stays bounded near a singularity


def tilt_velocity(sim: BallBox, orientation, hand_orientation, q) -> np.ndarray:
    """Joint velocities (7,) turning the hand from `hand_orientation` toward `orientation`
    (both x y z w, base frame = world: the scene's base is at the origin, unturned), at the
    arm's joint positions `q` (7,)."""
    fingers = [s[0] for s in sim.c.getJointStates(sim.id, FINGER_JOINTS)]
    q9 = [float(v) for v in q] + fingers
    zeros = [0.0] * len(q9)
    _, ja = sim.c.calculateJacobian(sim.id, HAND_LINK, [0.0, 0.0, 0.0], q9, zeros, zeros)
    js = list(sim.spec.strategy_joints)
    J = np.array(ja)[:, js]  # (3, k): the strategy joints' angular columns
    w = TILT_GAIN * rotvec_between(hand_orientation, orientation)
    qd = np.linalg.solve(J.T @ J + DAMPING**2 * np.eye(len(js)), J.T @ w)
    out = np.zeros(len(ARM_JOINTS))
    out[js] = qd
    return out
