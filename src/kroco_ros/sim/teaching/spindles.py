"""Heads on a vertical spindle with Coulomb friction, for the turn skill: a valve's
handle, a round knob or a bottle's cap; and `KeyDrive`, the coupling through which a
held key turns a head.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from ..robot import Panda
from .scenes import draw

# A turned head with its spindle, the valve's handle included. With a light cap
# (50 g) the friction motor acted like a damper (0.2 Nm per rad/s) instead of Coulomb
# friction; the wrist still measured exactly what the motor applied.
SPINDLE_MASS = 0.2


def _turnable(c, env, post, head, friction: float, face_friction: float = 0.5) -> None:
    """A fixed post (collision, visual, height) with a head (collision, visual, height) on
    a vertical revolute joint, link 0 of env.bodies['valve'], whatever the head's shape.
    `face_friction`: the head's own friction coefficient (Bullet multiplies it by the
    tool's 1)."""
    post_col, post_vis, h = post
    head_col, head_vis, hz = head
    b = c.createMultiBody(
        0,
        post_col,
        post_vis,
        list(env.centre + [0, 0, h / 2]),
        linkMasses=[SPINDLE_MASS],
        linkCollisionShapeIndices=[head_col],
        linkVisualShapeIndices=[head_vis],
        linkPositions=[[0, 0, h / 2 + hz / 2]],
        linkOrientations=[[0, 0, 0, 1]],
        linkInertialFramePositions=[[0, 0, 0]],
        linkInertialFrameOrientations=[[0, 0, 0, 1]],
        linkParentIndices=[0],
        linkJointTypes=[pb.JOINT_REVOLUTE],
        linkJointAxis=[[0, 0, 1]],
    )
    # Friction alone: PyBullet ignores a changeDynamics call on a link that also sets
    # damping (the head kept the default 0.5; see sim/teaching/holes.py).
    c.changeDynamics(b, 0, lateralFriction=face_friction)
    # Coulomb friction of the spindle: a velocity motor held at zero with a torque limit.
    c.setJointMotorControl2(b, 0, pb.VELOCITY_CONTROL, targetVelocity=0, force=friction)
    env.bodies['valve'] = b


class KeyDrive:
    """A key seated in its drive (the bar in a square drive, the flat plug in a screw's slot)
    turns the head with the hand: form closure. Bullet's box-in-box contacts do not hold
    it (a long key tilted in a square recess and jammed at 55-80 N; in a slot the contact
    points summed to 0.02-0.06 Nm while the spindle's friction took 0.9 Nm:
    docs/simulation.md), so the drive is a gear constraint between the wrist's roll joint
    (the Panda's joint 7, whose axis is the hand's z, the key's own) and the spindle,
    engaged while `engaged(t)` says the key is seated. The spindle's friction then acts
    through the constraint on the arm; the wrist sensor, between flange and hand, carries
    the moment the constraint transmits, which `moment_w` hands out (the constraint acts on
    the joint above the sensor, so no contact point reports it)."""

    def __init__(self, c, robot: Panda, head: int, engaged, max_torque: float = 20.0):
        self.c, self.robot, self.head = c, robot, head
        self.engaged = engaged  # real time -> whether the key is seated
        self.max_torque = float(max_torque)  # what the key holds before it would break [Nm]
        self.cid: int | None = None

    def set(self, t: float) -> None:
        on = bool(self.engaged(t))
        if on and self.cid is None:
            # A key goes in from above: the hand's z points down the spindle's axis (+z),
            # and turning the hand about it by +a turns joint 7 by -a (gear ratio 1).
            if float(self.robot.hand_R_w[2, 2]) > -0.7:
                raise ValueError('a key is seated from above, along the spindle')
            self.cid = self.c.createConstraint(
                self.robot.id, 6, self.head, 0, pb.JOINT_GEAR, [0, 0, 1], [0, 0, 0], [0, 0, 0]
            )
            # erp 0: the constraint couples the speeds only; the angle the key met the
            # head at is where it stays.
            self.c.changeConstraint(self.cid, gearRatio=1.0, maxForce=self.max_torque, erp=0.0)
        elif not on and self.cid is not None:
            self.c.removeConstraint(self.cid)
            self.cid = None

    def moment_w(self) -> np.ndarray:
        """The moment the drive puts on the robot now (world frame) [Nm]: the reaction of
        the torque it turns the head with, about the spindle's axis."""
        if self.cid is None:
            return np.zeros(3)
        # The torque the constraint applied in the last physics step, on the head about +z
        # (its sign and size against the spindle's friction: tests/sim/test_sim_physics.py).
        tau = float(self.c.getConstraintState(self.cid)[0])
        return np.array([0.0, 0.0, -tau])


def build_valve(c, env, spec, rng):
    """A valve's handle (a box) on a fixed post, turned about the post's axis."""
    kx, ky, kz = (float(v) for v in spec['knob'])
    h = float(spec['height'])
    friction = draw(rng, spec['friction_torque'])
    post = c.createCollisionShape(pb.GEOM_CYLINDER, radius=0.02, height=h)
    post_vis = c.createVisualShape(
        pb.GEOM_CYLINDER, radius=0.02, length=h, rgbaColor=[0.5, 0.5, 0.55, 1]
    )
    knob = c.createCollisionShape(pb.GEOM_BOX, halfExtents=[kx / 2, ky / 2, kz / 2])
    knob_vis = c.createVisualShape(
        pb.GEOM_BOX, halfExtents=[kx / 2, ky / 2, kz / 2], rgbaColor=[0.8, 0.1, 0.1, 1]
    )
    _turnable(c, env, (post, post_vis, h), (knob, knob_vis, kz), friction)
    env.params.update(
        friction_torque=friction, knob=(kx, ky, kz), top=h + kz, knob_centre_z=h + kz / 2
    )


def build_spindle(c, env, spec, rng):
    """A round head on a vertical spindle with Coulomb friction (turn): a knob on a
    post, or a bottle's cap (the bottle held fixed)."""
    head = spec['head']
    friction = draw(rng, spec['friction_torque'])
    h = draw(rng, spec['height'])  # the post (or bottle) the head sits on
    post_r = draw(rng, spec['post_radius'])
    post = c.createCollisionShape(pb.GEOM_CYLINDER, radius=post_r, height=h)
    post_vis = c.createVisualShape(
        pb.GEOM_CYLINDER, radius=post_r, length=h, rgbaColor=[0.5, 0.5, 0.55, 1]
    )
    # A round knob or cap, grasped across its diameter.
    r = draw(rng, spec['head_radius'])
    hz = draw(rng, spec['head_height'])
    col = c.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=hz)
    vis = c.createVisualShape(pb.GEOM_CYLINDER, radius=r, length=hz, rgbaColor=[0.8, 0.2, 0.1, 1])
    env.params['head_radius'] = r
    # Without a face_friction of its own, a head has Bullet's default 0.5 (which knobs
    # and caps have always had: their scenes and tests are tuned on it).
    face = draw(rng, spec['face_friction']) if 'face_friction' in spec else 0.5
    env.params['face_friction'] = face
    _turnable(c, env, (post, post_vis, h), (col, vis, hz), friction, face)
    env.params.update(
        friction_torque=friction,
        head=head,
        grip_width=2 * r,
        top=h + hz,
        knob_centre_z=h + hz / 2,
        angle=tuple(spec['angle']),
    )
    if 'press' in spec:
        env.params['press'] = tuple(spec['press'])
    # Turned with a key in its drive (KeyDrive); `drive:` names the kind, for the reader.
    env.params['keyed'] = 'drive' in spec
