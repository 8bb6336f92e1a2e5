"""A part the teacher lets go where it belongs (family `ending`: let_go, issue 19): the peg
left in its hole. A tool fixed to the hand as a link of the robot's model (tools.py)
cannot be let go; this part is a body of its own, held by the fingers' squeeze and
friction alone, and left behind when they open.

The sensor and the controller treat it as a real arm treats a configured payload: while
the part is held, the controller carries its weight (a feedforward at the tool centre
point) and the published wrench has its weight taken out (the compensation a tool fixed
to the hand gets from being part of the model, docs/simulation.md "Wrench"). The fingers'
contact forces on it are sensed as any contact is: whatever the hole does to the part
reaches the wrist through them. The part is let go once the gripper has been told to
open and no finger touches it any more: from then on nothing of it is carried or
compensated (the sensor no longer carries its weight), and a finger touching it is a
contact with the environment. While it is held, the fingers' contacts with it are not
contacts with the environment (the teacher's ground truth); its own contacts with anything
but the robot are.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from kroco_ros.core.geometry import cross_f

from ..robot import FINGER_JOINTS, Panda
from ..tools import Tool
from ..world import GRAVITY

PART_FRICTION = 1.0  # the part's own friction coefficient (Bullet multiplies it by the fingers' 1)
# [N] per finger: holds 40 N along the part (the insert presses with at most 18 N)
GRIP_FORCE = 20.0


class HeldPart:
    """The grasped `tool` as a loose body in the fingers of `robot` (built for the bare
    gripper with the tool's centre point). `opened(t)` says whether the teacher has told
    the fingers to open by real time t."""

    def __init__(self, c, robot: Panda, tool: Tool, opened):
        self.c, self.robot, self.tool = c, robot, tool
        self.opened = opened
        self.mass = float(tool.mass)
        if tool.shape == 'box':
            col = c.createCollisionShape(pb.GEOM_BOX, halfExtents=[s / 2 for s in tool.size])
            vis = c.createVisualShape(
                pb.GEOM_BOX, halfExtents=[s / 2 for s in tool.size], rgbaColor=[0.7, 0.5, 0.3, 1]
            )
        else:
            col = c.createCollisionShape(pb.GEOM_CYLINDER, radius=tool.radius, height=tool.length)
            vis = c.createVisualShape(
                pb.GEOM_CYLINDER,
                radius=tool.radius,
                length=tool.length,
                rgbaColor=[0.7, 0.5, 0.3, 1],
            )
        # Its centre along the hand's z axis, as the fixed tool's link sits (tools.py).
        self.offset = tool.top + tool.length / 2
        self.id = c.createMultiBody(self.mass, col, vis, [0, 0, -10])
        c.changeDynamics(
            self.id, -1, lateralFriction=PART_FRICTION, linearDamping=0, angularDamping=0
        )
        self.held = True

    def place(self) -> None:
        """Put the part between the fingers at the hand's pose and velocity now, the fingers
        closed on it and squeezing (their command: fully closed)."""
        r, c = self.robot, self.c
        pos = r.hand_pos_w + r.hand_R_w[:, 2] * self.offset
        c.resetBasePositionAndOrientation(self.id, pos.tolist(), r.hand_orn_w.tolist())
        w = r.R_base @ r.tcp_omega
        v = r.R_base @ r.tcp_vel + np.cross(w, pos - r.tcp_pos_w)
        c.resetBaseVelocity(self.id, v.tolist(), w.tolist())
        for j in FINGER_JOINTS:
            c.resetJointState(r.id, j, self.tool.grip_opening / 2)
        # Geared, as the Franka hand's fingers are: the part cannot slide along the closing
        # direction between them (two independent fingers at their force limit let it: it
        # drifted 12 mm off the hand's axis on the way to the hole, measured). Squeezed with
        # GRIP_FORCE: Bullet's contact points on a part squeezed between flat pads sum to a
        # moment that is not there (in free motion, the plug: 0.28 Nm at 60 N, 0.05 Nm at
        # 25 N, 0.04 at 15 N; the bar 0.16, 0.04, 0.014; the round peg none).
        grip_handles(r, force=GRIP_FORCE)
        r.opening_cmd = 0.0
        r._set_fingers(0.0)

    def update(self, t: float) -> None:
        """Before a physics step at real time t: let go once the fingers were told to open
        and none touches the part."""
        if self.held and self.opened(t) and not self._fingers_touch():
            self.held = False

    def _fingers_touch(self) -> bool:
        return any(
            cp[3] in FINGER_JOINTS
            for cp in self.c.getContactPoints(bodyA=self.robot.id, bodyB=self.id)
        )

    def weight_w(self) -> tuple[np.ndarray, np.ndarray]:
        """The part's weight and its centre of mass (world), while held."""
        pos = np.asarray(self.c.getBasePositionAndOrientation(self.id)[0])
        return np.array([0.0, 0.0, -GRAVITY * self.mass]), pos

    def payload_base(self) -> np.ndarray | None:
        """The wrench the controller adds at the tool centre point to carry the part
        (base frame: force, moment), or None once it is let go."""
        if not self.held:
            return None
        r = self.robot
        w, com = self.weight_w()
        f = -w
        m = np.array(cross_f((com - r.tcp_pos_w).tolist(), f.tolist()))  # np.cross's bits
        return np.concatenate([r.to_base(f), r.to_base(m)])

    def compensation_w(self, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the published wrench takes out while the part is held: its weight (world)
        and that weight's moment about `origin`, the sensor point."""
        if not self.held:
            return np.zeros(3), np.zeros(3)
        w, com = self.weight_w()
        return w, np.cross(com - origin, w)

    def touching(self) -> bool:
        """Whether the part touches anything but the robot (while held, the robot's
        contact with the environment through it)."""
        rid = self.robot.id
        return any(cp[2] != rid and cp[9] > 0.0 for cp in self.c.getContactPoints(bodyA=self.id))

    def excluded(self) -> int | None:
        """The body whose contacts with the robot are no contacts with the environment:
        the part while it is held."""
        return self.id if self.held else None


def grip_handles(robot: Panda, force: float, max_force: float = 100.0) -> int:
    """Set the fingers up for a grasp that must carry a load across them (a lever, a
    crank, a part let go): close with `force` [N] per finger (a Franka grasp's force is
    set per grasp) and gear them to each other, as the Franka hand's one motor does.
    Geared, they move symmetrically and a pull across the closing direction is carried by
    the gear; two independent fingers each pushing at their force limit hold no net force
    (the pair slid along: on 2 of 4 levers the hand then turned the bar by its wrist's
    moment alone, 1 N of force; a held peg drifted 12 mm off the hand's axis). PyBullet
    ignores the URDF's mimic tag (docs/simulation.md); the gear is internal to the robot,
    which the sensor's contact sum does not see. The gear constraint's id."""
    robot.finger_force = float(force)
    a, b = FINGER_JOINTS
    c = robot.c
    cid = c.createConstraint(
        robot.id, a, robot.id, b, pb.JOINT_GEAR, [1, 0, 0], [0, 0, 0], [0, 0, 0]
    )
    # Ratio -1: equal openings (the two joints' axes are opposite); erp keeps them equal.
    c.changeConstraint(cid, gearRatio=-1.0, erp=0.1, maxForce=max_force)
    return cid
