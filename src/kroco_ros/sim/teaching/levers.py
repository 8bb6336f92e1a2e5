"""Levers and cranks for the turn skill (issue 19: turning by a lever or a crank with the
bare gripper): a handle on a revolute joint with Coulomb friction, grasped off the axis
and swung or wound round it, the hand following the arc or the circle.

A lever is a bar on an axis, vertical (a ball valve's handle, swung in the table's plane)
or horizontal (a machine's control lever standing up from its pivot, swung to and fro). A crank is an arm on a
vertical axis (a winch on the table) with an upright handle at its end that spins on a
pin of its own, so the hand winds it round without turning itself.

Plain shapes only. The bar (the crank's arm) is the joint's own link: a convex hull of its
corners from the axis out, so its shape needs no offset from the link's frame. Measured,
all three other ways went wrong: a compound shape, even one child with an offset
(`collisionFramePosition`), has its friction reported with the wrong sign (+0.16 W of
friction power on a block slid over it, -0.16 W on a plain box); a bar fixed to a hub
link (`JOINT_FIXED`) let the grasped lever's joint velocity run away from its position
(+0.66 rad/s reported while it turned the other way), so its friction motor pushed. The
bar's centre of mass is then on the axis (a balanced lever: no gravity torque). The
crank's handle is a second link on a pin at the arm's end. The joint's friction is a
velocity motor held at zero with a torque limit, like the spindles' (spindles.py): the
environment resists with its friction torque, and the work the hand does on the handle
is what the friction dissipates.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from .scenes import draw

# The bar or the crank's arm [kg]: as heavy as a spindle (spindles.py SPINDLE_MASS: a
# light one made the friction motor act as a damper); the crank's handle.
BAR_MASS = 0.2
HANDLE_MASS = 0.05
GREY = [0.5, 0.5, 0.55, 1]
RED = [0.8, 0.15, 0.1, 1]


def _post(c, r: float, h: float):
    col = c.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=h)
    vis = c.createVisualShape(pb.GEOM_CYLINDER, radius=r, length=h, rgbaColor=GREY)
    return col, vis


def _bar(c, x0: float, x1: float, width: float, thick: float, color):
    """A bar from x0 to x1 along its frame's x (width along y, thickness along z): a
    convex hull of its corners (collision) and a box (visual), both in the link's frame."""
    corners = [
        [x, y, z]
        for x in (x0, x1)
        for y in (-width / 2, width / 2)
        for z in (-thick / 2, thick / 2)
    ]
    col = c.createCollisionShape(pb.GEOM_MESH, vertices=corners)
    half = [(x1 - x0) / 2, width / 2, thick / 2]
    vis = c.createVisualShape(
        pb.GEOM_BOX, halfExtents=half, rgbaColor=color, visualFramePosition=[(x0 + x1) / 2, 0, 0]
    )
    return col, vis


def build_lever(c, env, spec, rng):
    """A lever: a bar on a revolute axis with friction, on a fixed post. Vertical axis (a
    ball valve's lever): the bar lies on top of the post, swung in the table's plane, and
    the teacher grasps it from above, near its end. Horizontal axis (along a table axis;
    a machine's control lever, a gear stick): the bar stands up from a pivot beside the
    post's top and is swung to and fro, grasped from above at its top, the hand pointing
    down along it."""
    axis_kind = spec['axis']
    friction = draw(rng, spec['friction_torque'])
    length = draw(rng, spec['length'])  # from the axis to the bar's end
    width, thick = (float(v) for v in spec['bar'])  # across the fingers; along the axis
    h = draw(rng, spec['height'])  # the axis above the table
    post_r = float(spec['post_radius'])
    if axis_kind == 'vertical':
        axis = np.array([0.0, 0.0, 1.0])
        post_h = h - thick / 2 - 0.002  # the joint carries the bar clear of the post
        pivot = env.centre + [0, 0, h]
        # The bar's direction at zero angle: along x (the teacher's plan turns it where it
        # wants it, as it does a valve's handle).
        out = np.array([1.0, 0.0, 0.0])
    else:
        # Along the table axis nearest the line from the robot (at the origin) to the
        # lever, so the fingers close across the swing with the hand at a comfortable
        # yaw (the arm stands at about that yaw: sim/scenes.yaml `lateral`); across it,
        # the tilting wrist passes its singularity.
        d = env.centre / np.linalg.norm(env.centre)
        axis = np.eye(3)[int(abs(d[1]) > abs(d[0]))]
        axis = axis if axis @ d >= 0.0 else -axis
        post_h = h + 0.01
        pivot = env.centre + axis * (post_r + thick / 2 + 0.004) + [0, 0, h]
        out = np.array([0.0, 0.0, 1.0])  # upright at zero angle
    # The bar's frame: x along the bar, y across it in the plane of the swing (the way the
    # fingers close on it), z along the axis.
    bar_orn = _frame_quat(out, np.cross(axis, out))
    post_col, post_vis = _post(c, post_r, post_h)
    bar_col, bar_vis = _bar(c, -width / 2, length, width, thick, RED)
    base_pos = env.centre + [0, 0, post_h / 2]
    # Link 0: the bar, turning about `axis` (its frame's z) at the pivot.
    b = c.createMultiBody(
        0,
        post_col,
        post_vis,
        list(base_pos),
        linkMasses=[BAR_MASS],
        linkCollisionShapeIndices=[bar_col],
        linkVisualShapeIndices=[bar_vis],
        linkPositions=[list(pivot - base_pos)],
        linkOrientations=[bar_orn],
        linkInertialFramePositions=[[0, 0, 0]],
        linkInertialFrameOrientations=[[0, 0, 0, 1]],
        linkParentIndices=[0],
        linkJointTypes=[pb.JOINT_REVOLUTE],
        linkJointAxis=[[0, 0, 1]],
    )
    _no_damping(c, b)
    c.changeDynamics(b, 0, lateralFriction=1.0)  # a rubber grip on the bar
    c.setJointMotorControl2(b, 0, pb.VELOCITY_CONTROL, targetVelocity=0, force=friction)
    env.bodies['valve'] = b  # the turned joint is link 0, as a spindle's
    env.params.update(
        friction_torque=friction,
        axis=axis,
        axis_kind=axis_kind,
        pivot=pivot,
        out=out,
        length=length,
        grip_width=width,
        thickness=thick,
        grip=tuple(spec['grip']),
        angle=tuple(spec['angle']),
        span=tuple(spec.get('span', (-np.pi, np.pi))),
    )


def build_crank(c, env, spec, rng):
    """A crank on a vertical axis (a winch on the table): an arm turning with friction on
    a fixed post, an upright handle at the arm's end on a pin of its own."""
    friction = draw(rng, spec['friction_torque'])
    radius = draw(rng, spec['radius'])  # the handle's axis from the crank's
    h = draw(rng, spec['height'])  # the arm's middle above the table
    hr = draw(rng, spec['handle_radius'])
    hl = draw(rng, spec['handle_length'])
    arm_w, arm_t = (float(v) for v in spec['arm'])
    post_r = float(spec['post_radius'])
    az = draw(rng, [0.0, 2 * np.pi])
    out = np.array([np.cos(az), np.sin(az), 0.0])
    post_h = h - arm_t / 2 - 0.002  # the joint carries the arm clear of the post
    base_pos = env.centre + [0, 0, post_h / 2]
    pivot = env.centre + [0, 0, h]
    post_col, post_vis = _post(c, post_r, post_h)
    # The arm runs from the axis to the handle's pin (and a little beyond).
    arm_col, arm_vis = _bar(c, -arm_w / 2, radius + arm_w / 2, arm_w, arm_t, GREY)
    handle_col = c.createCollisionShape(pb.GEOM_CYLINDER, radius=hr, height=hl)
    handle_vis = c.createVisualShape(pb.GEOM_CYLINDER, radius=hr, length=hl, rgbaColor=RED)
    arm_orn = _frame_quat(out, np.cross([0.0, 0.0, 1.0], out))
    # In the arm's frame (x along the arm, from the axis): the pin at its far end, the
    # handle standing on the arm.
    pin = [radius, 0.0, arm_t / 2 + hl / 2 + 0.001]
    b = c.createMultiBody(
        0,
        post_col,
        post_vis,
        list(base_pos),
        linkMasses=[BAR_MASS, HANDLE_MASS],
        linkCollisionShapeIndices=[arm_col, handle_col],
        linkVisualShapeIndices=[arm_vis, handle_vis],
        linkPositions=[list(pivot - base_pos), pin],
        linkOrientations=[arm_orn, [0, 0, 0, 1]],
        linkInertialFramePositions=[[0, 0, 0]] * 2,
        linkInertialFrameOrientations=[[0, 0, 0, 1]] * 2,
        linkParentIndices=[0, 1],
        linkJointTypes=[pb.JOINT_REVOLUTE, pb.JOINT_REVOLUTE],
        linkJointAxis=[[0, 0, 1], [0, 0, 1]],
    )
    _no_damping(c, b)
    c.changeDynamics(b, 1, lateralFriction=1.0)  # a rubber grip on the handle
    c.setJointMotorControl2(b, 0, pb.VELOCITY_CONTROL, targetVelocity=0, force=friction)
    # The handle spins on its pin almost freely.
    pin_friction = float(spec['pin_friction'])
    c.setJointMotorControl2(b, 1, pb.VELOCITY_CONTROL, targetVelocity=0, force=pin_friction)
    env.bodies['valve'] = b
    env.params.update(
        friction_torque=friction,
        axis=np.array([0.0, 0.0, 1.0]),
        axis_kind='vertical',
        pivot=pivot,
        out=out,
        radius=radius,
        grip_width=2 * hr,
        handle_bottom=h + arm_t / 2 + 0.001,
        handle_length=hl,
        angle=tuple(spec['angle']),
        pin_friction=pin_friction,
    )


def _frame_quat(x: np.ndarray, y: np.ndarray) -> list[float]:
    """The orientation whose x and y axes are the given orthonormal directions."""
    z = np.cross(x, y)
    R = np.column_stack([x, y, z])
    # A rotation matrix to a quaternion (x y z w), by the largest of the four terms.
    w = np.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    xq = np.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2
    yq = np.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2
    zq = np.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2
    xq = np.copysign(xq, R[2, 1] - R[1, 2])
    yq = np.copysign(yq, R[0, 2] - R[2, 0])
    zq = np.copysign(zq, R[1, 0] - R[0, 1])
    q = np.array([xq, yq, zq, w])
    return list(q / np.linalg.norm(q))


def _no_damping(c, b: int) -> None:
    for j in range(-1, c.getNumJoints(b)):
        c.changeDynamics(b, j, linearDamping=0, angularDamping=0)
