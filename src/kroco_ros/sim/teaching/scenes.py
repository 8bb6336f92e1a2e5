"""Environments of the simulated teaching (paper Fig. 8), built from sim/scenes.yaml.

The world frame is the table's frame: the table top is z = 0 and every environment is
aligned with the table's axes. The robot base stands at the origin at a random yaw, so
motions along the table's axes are diagonal in the base frame (slides along the table's
axes keep Bullet's cone friction right: docs/simulation.md "Friction").

The robot is created before any other body: `getContactPoints` reports friction as
acting on whichever body was created first, so the sensor's sum needs that order.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb
import yaml
from pybullet_utils import bullet_client

from ..robot import Panda
from ..tools import Tool, sim_dir


@functools.cache
def load_scenes() -> dict:
    return yaml.safe_load((sim_dir() / 'scenes.yaml').read_text())


def draw(rng: np.random.Generator, spec):
    """A value from a scene description: a number, [lo, hi] or a list of ranges."""
    if isinstance(spec, (int, float)):
        return float(spec)
    if isinstance(spec, list) and spec and isinstance(spec[0], list):
        return np.array([draw(rng, s) for s in spec])
    lo, hi = spec
    return float(rng.uniform(lo, hi))


@dataclass
class Environment:
    """What the teacher needs to know about an environment (world frame)."""

    name: str
    kind: str
    centre: np.ndarray  # work point on the table
    bodies: dict[str, int] = field(default_factory=dict)
    params: dict = field(default_factory=dict)


@dataclass
class Scene:
    client: bullet_client.BulletClient
    robot: Panda
    tool: Tool
    env: Environment
    physics_hz: float
    base_yaw: float


def _box(c, half, pos, mass=0.0, friction=0.5, color=(0.6, 0.45, 0.3, 1), orn=(0, 0, 0, 1)):
    col = c.createCollisionShape(pb.GEOM_BOX, halfExtents=list(half))
    vis = c.createVisualShape(pb.GEOM_BOX, halfExtents=list(half), rgbaColor=list(color))
    b = c.createMultiBody(mass, col, vis, list(pos), list(orn))
    c.changeDynamics(b, -1, lateralFriction=friction)
    return b


def build(
    c: bullet_client.BulletClient,
    robot_factory,
    env_name: str,
    rng: np.random.Generator,
    centre: np.ndarray,
) -> tuple[Panda, Environment]:
    """Create the robot first, then the table and the environment `env_name` at `centre`."""
    cfg = load_scenes()
    spec = cfg['environments'][env_name]
    robot = robot_factory()
    table = c.createMultiBody(0, c.createCollisionShape(pb.GEOM_PLANE), -1, [0, 0, 0])
    c.changeDynamics(table, -1, lateralFriction=float(cfg['world']['table_friction']))
    env = Environment(env_name, spec['kind'], centre.copy(), {'table': table})
    builder = _BUILDERS.get(spec['kind'])
    if builder is not None:
        builder(c, env, spec, rng)
    return robot, env


def _block(c, env, spec, rng):
    size = draw(rng, spec['size'])
    env.params.update(size=size, top=float(size[2]), friction=float(spec['friction']))
    env.bodies['block'] = _box(
        c, size / 2, env.centre + [0, 0, size[2] / 2], friction=float(spec['friction'])
    )


def _pad(c, env, spec, rng):
    # A compliant pad: Bullet's contact stiffness and damping make it give under a press
    # (in series with the tool's own contact stiffness).
    size = draw(rng, spec['size'])
    k = draw(rng, spec['stiffness'])
    mu = float(spec['friction'])
    b = _box(c, size / 2, env.centre + [0, 0, size[2] / 2], friction=mu, color=(0.2, 0.3, 0.8, 1))
    c.changeDynamics(b, -1, contactStiffness=k, contactDamping=0.02 * k)
    env.bodies['pad'] = b
    env.params.update(size=size, top=float(size[2]), friction=mu, stiffness=k)


def _post(c, env, spec, rng):
    # An upright cylinder fixed on the table: a contour round its side.
    r, h = draw(rng, spec['radius']), draw(rng, spec['height'])
    mu = float(spec['friction'])
    col = c.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=h)
    vis = c.createVisualShape(pb.GEOM_CYLINDER, radius=r, length=h, rgbaColor=[0.5, 0.4, 0.3, 1])
    b = c.createMultiBody(0, col, vis, list(env.centre + [0, 0, h / 2]))
    c.changeDynamics(b, -1, lateralFriction=mu)
    env.bodies['post'] = b
    env.params.update(radius=r, height=h, top=h, friction=mu)


def _surface(c, env, spec, rng):
    thick = 0.01
    mu = float(spec['friction'])
    env.params.update(top=thick, friction=mu)
    color = (0.3 + 0.5 * mu, 0.4, 0.7 - 0.4 * mu, 1)
    env.bodies['surface'] = _box(
        c, (0.25, 0.25, thick / 2), env.centre + [0, 0, thick / 2], friction=mu, color=color
    )


def _form(c, env, spec, rng):
    # A half cylinder lying along the table's y axis: its top is a circular arc in x-z.
    r = draw(rng, spec['radius'])
    w = float(spec['width'])
    mu = float(spec['friction'])
    col = c.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=w)
    vis = c.createVisualShape(pb.GEOM_CYLINDER, radius=r, length=w, rgbaColor=[0.7, 0.5, 0.3, 1])
    orn = pb.getQuaternionFromEuler((np.pi / 2, 0, 0))
    b = c.createMultiBody(0, col, vis, list(env.centre), orn)
    c.changeDynamics(b, -1, lateralFriction=mu)
    env.bodies['form'] = b
    env.params.update(radius=r, width=w, friction=mu)


def _box_edges(c, env, spec, rng):
    # A box with rounded vertical edges, one convex hull: a tool pressed on a side can
    # follow it round the corner to the next side. (A compound of boxes and cylinders
    # has internal edges at the seams that catch a sliding tool.)
    size = draw(rng, spec['size'])
    r = draw(rng, spec['corner_radius'])
    mu = float(spec['friction'])
    sx, sy, sz = size
    verts = []
    for i, j, a0 in ((1, 1, 0.0), (-1, 1, np.pi / 2), (-1, -1, np.pi), (1, -1, 1.5 * np.pi)):
        for a in np.linspace(a0, a0 + np.pi / 2, 16):
            x, y = i * (sx / 2 - r) + r * np.cos(a), j * (sy / 2 - r) + r * np.sin(a)
            verts += [[x, y, -sz / 2], [x, y, sz / 2]]
    col = c.createCollisionShape(pb.GEOM_MESH, vertices=verts)
    vis = c.createVisualShape(
        pb.GEOM_BOX, halfExtents=[sx / 2, sy / 2, sz / 2], rgbaColor=[0.6, 0.45, 0.3, 1]
    )
    b = c.createMultiBody(0, col, vis, list(env.centre + [0, 0, sz / 2]))
    c.changeDynamics(b, -1, lateralFriction=mu)
    env.bodies['box'] = b
    env.params.update(size=size, top=float(sz), friction=mu, corner_radius=r)


def _hole(c, env, spec, rng):
    # Four walls and a floor: far below the 16 child shapes a compound keeps (docs/simulation.md).
    depth = draw(rng, spec['depth'])
    mu = float(spec['friction'])
    env.params.update(depth=depth, clearance=float(spec['clearance']), friction=mu)
    env.params['shape'] = spec.get('shape', 'square')
    if 'rail_friction' in spec:
        # The part with the hole is a carriage on a rail along one table axis: it gives
        # way once the peg leans on its wall harder than the rail's Coulomb friction.
        env.params['rail_friction'] = draw(rng, spec['rail_friction'])
        env.params['mass'] = draw(rng, spec['mass'])
        env.params['rail_axis'] = np.eye(3)[int(rng.integers(2))]
    env.params['pending'] = True  # the hole's width depends on the peg: see make_hole


def _peg_half_extents(tool: Tool) -> tuple[float, float]:
    """Half extents of a grasped peg across the hand's x and y axes."""
    if tool.shape == 'box':
        return tool.size[0] / 2, tool.size[1] / 2
    if tool.shape == 'cylinder':
        return tool.radius, tool.radius
    return tool.grip_opening / 2, tool.grip_opening / 2


def _hole_walls(shape: str, ax: float, ay: float, depth: float, wall: float, floor: float):
    """Child boxes (half extents, positions, orientations) of a hole of half widths
    ax, ay (shape 'square'/'slot') or inner radius ax ('round': 12 staves, so 13
    children, below the 16 a compound keeps)."""
    outer_x, outer_y = ax + wall, ay + wall
    halves = [(outer_x, outer_y, floor / 2)]
    poss: list[tuple[float, float, float]] = [(0, 0, floor / 2)]
    orns = [(0, 0, 0, 1)]
    if shape == 'round':
        n = 12
        half_len = (ax + wall) * np.tan(np.pi / n)
        for k in range(n):
            th = 2 * np.pi * k / n
            halves.append((wall / 2, half_len, depth / 2))
            r = ax + wall / 2
            poss.append((r * np.cos(th), r * np.sin(th), floor + depth / 2))
            orns.append(tuple(pb.getQuaternionFromEuler((0, 0, th))))
        return halves, poss, orns
    for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        if sx:
            halves.append((wall / 2, outer_y, depth / 2))
            poss.append((sx * (ax + wall / 2), 0, floor + depth / 2))
        else:
            halves.append((ax, wall / 2, depth / 2))
            poss.append((0, sy * (ay + wall / 2), floor + depth / 2))
        orns.append((0, 0, 0, 1))
    return halves, poss, orns


def make_hole(c, env: Environment, tool: Tool, base_yaw: float) -> None:
    """The hole, sized to the grasped peg: square (today's peg_hole), a narrow slot
    (a plug in a socket) with its long side along the hand's x axis (the teacher holds
    a square peg along the table axis nearest the base's yaw), or round; in a fixed
    block or in a carriage on a rail."""
    depth = env.params['depth']
    cl = env.params['clearance']
    shape = env.params['shape']
    hx, hy = _peg_half_extents(tool)
    if shape == 'square':
        ax = ay = max(hx, hy) + cl
    elif shape == 'round':
        ax = ay = float(np.hypot(hx, hy) if tool.shape == 'box' else hx) + cl
    else:  # slot: the peg's own section plus clearance, turned with the hand
        ax, ay = hx + cl, hy + cl
        if int(round(base_yaw / (np.pi / 2))) % 2:
            ax, ay = ay, ax
    wall = 0.04
    floor = 0.01
    lift = 0.003 if 'rail_friction' in env.params else 0.0  # the carriage rides on its rail
    halves, poss, orns = _hole_walls(shape, ax, ay, depth, wall, floor)
    n = len(halves)
    col = c.createCollisionShapeArray(
        [pb.GEOM_BOX] * n,
        halfExtents=[list(h) for h in halves],
        collisionFramePositions=[list(p) for p in poss],
        collisionFrameOrientations=[list(o) for o in orns],
    )
    vis = c.createVisualShapeArray(
        [pb.GEOM_BOX] * n,
        halfExtents=[list(h) for h in halves],
        visualFramePositions=[list(p) for p in poss],
        visualFrameOrientations=[list(o) for o in orns],
    )
    mu = env.params['friction']
    if 'rail_friction' in env.params:
        rail = c.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.15, 0.15, lift / 2])
        b = c.createMultiBody(
            0,
            rail,
            -1,
            list(env.centre + [0, 0, lift / 2]),
            linkMasses=[env.params['mass']],
            linkCollisionShapeIndices=[col],
            linkVisualShapeIndices=[vis],
            linkPositions=[[0, 0, lift / 2]],
            linkOrientations=[[0, 0, 0, 1]],
            linkInertialFramePositions=[[0, 0, floor + depth / 2]],
            linkInertialFrameOrientations=[[0, 0, 0, 1]],
            linkParentIndices=[0],
            linkJointTypes=[pb.JOINT_PRISMATIC],
            linkJointAxis=[list(env.params['rail_axis'])],
        )
        c.changeDynamics(b, 0, lateralFriction=mu, linearDamping=0, angularDamping=0)
        # Coulomb friction of the rail: a velocity motor held at zero with a force limit.
        c.setJointMotorControl2(
            b, 0, pb.VELOCITY_CONTROL, targetVelocity=0, force=env.params['rail_friction']
        )
    else:
        b = c.createMultiBody(0, col, vis, list(env.centre))
        c.changeDynamics(b, -1, lateralFriction=mu)
    env.bodies['hole'] = b
    env.params.update(half_width=ax, half_widths=(ax, ay), top=lift + floor + depth)
    env.params['bottom'] = lift + floor
    env.params.pop('pending', None)


# A turned head with its spindle, the valve's handle included. With a light cap
# (50 g) the friction motor acted like a damper (0.2 Nm per rad/s) instead of Coulomb
# friction; the wrist still measured exactly what the motor applied.
SPINDLE_MASS = 0.2


def _turnable(c, env, post, head, friction: float, face_friction: float = 1.0) -> None:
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
    c.changeDynamics(b, 0, lateralFriction=face_friction, linearDamping=0, angularDamping=0)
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
        # (its sign and size against the spindle's friction: tests/core/test_sim_physics.py).
        tau = float(self.c.getConstraintState(self.cid)[0])
        return np.array([0.0, 0.0, -tau])


def _valve(c, env, spec, rng):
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


def _loose_box(c, env, spec, rng):
    size = draw(rng, spec['size'])
    mass = draw(rng, spec['mass'])
    mu = draw(rng, spec['friction'])
    b = _box(
        c,
        size / 2,
        env.centre + [0, 0, size[2] / 2],
        mass=mass,
        friction=mu,
        color=(0.8, 0.7, 0.4, 1),
    )
    # Bullet multiplies the two bodies' friction coefficients: scale the box's so that
    # box on table gives mu.
    table_mu = float(load_scenes()['world']['table_friction'])
    c.changeDynamics(b, -1, lateralFriction=mu / table_mu, linearDamping=0, angularDamping=0)
    env.bodies['box'] = b
    env.params.update(size=size, mass=mass, friction=mu, top=float(size[2]))


def _spindle(c, env, spec, rng):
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
    face = draw(rng, spec['face_friction']) if 'face_friction' in spec else 1.0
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


def _loose_object(c, env, spec, rng):
    """A loose box or upright cylinder (push), on the table or on a sheet of another
    friction (a rubber mat, a PTFE sheet)."""
    mass = draw(rng, spec['mass'])
    mu = draw(rng, spec['friction'])  # object on the ground under it
    floor = 0.0
    ground_mu = float(load_scenes()['world']['table_friction'])
    if 'ground' in spec:
        floor = 0.004
        ground_mu = 1.0
        env.bodies['ground'] = _box(
            c,
            (0.3, 0.3, floor / 2),
            env.centre + [0, 0, floor / 2],
            friction=ground_mu,
            color=(0.2, 0.2, 0.2, 1) if spec['ground'] == 'rubber' else (0.95, 0.95, 0.95, 1),
        )
    if spec.get('shape') == 'cylinder':
        r, hz = draw(rng, spec['radius']), draw(rng, spec['height'])
        col = c.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=hz)
        vis = c.createVisualShape(
            pb.GEOM_CYLINDER, radius=r, length=hz, rgbaColor=[0.7, 0.7, 0.75, 1]
        )
        b = c.createMultiBody(mass, col, vis, list(env.centre + [0, 0, floor + hz / 2]))
        size = np.array([2 * r, 2 * r, hz])
    else:
        size = draw(rng, spec['size'])
        b = _box(
            c,
            size / 2,
            env.centre + [0, 0, floor + size[2] / 2],
            mass=mass,
            friction=1.0,
            color=(0.8, 0.7, 0.4, 1),
        )
    # Bullet multiplies the two bodies' coefficients: scale the object's so that
    # object on ground gives mu.
    c.changeDynamics(b, -1, lateralFriction=mu / ground_mu, linearDamping=0, angularDamping=0)
    env.bodies['box'] = b
    env.params.update(
        size=size,
        mass=mass,
        friction=mu,
        top=float(floor + size[2]),
        floor=floor,
        shape=spec.get('shape', 'box'),
    )


def _person(c, env, spec, rng):
    """A person's hand on the held object (hand-over): the ranges the teacher's plan
    draws from (no body: the pull is a force applied by script)."""
    env.params.update({k: v for k, v in spec.items() if k != 'kind'})


def _person_palm(c, env, spec, rng):
    """A person's palm that presses on the held object from the side (hand-over by
    contact): a light box held by a force-limited constraint the plan moves."""
    env.params.update({k: v for k, v in spec.items() if k != 'kind'})
    half = [0.04, 0.015, 0.03]  # a hand's width, thickness, and the height it presses with
    col = c.createCollisionShape(pb.GEOM_BOX, halfExtents=half)
    vis = c.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[0.9, 0.7, 0.6, 1])
    park = env.centre + [0, 0, 1.0]
    b = c.createMultiBody(float(spec['palm_mass']), col, vis, list(park))
    c.changeDynamics(b, -1, lateralFriction=0.8, linearDamping=0, angularDamping=0)
    cid = c.createConstraint(b, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], list(park))
    c.changeConstraint(cid, list(park), maxForce=5.0)
    env.bodies['palm'] = b
    env.params.update(palm_constraint=cid, palm_half=half, park=park)


_BUILDERS = {
    'block': _block,
    'pad': _pad,
    'post': _post,
    'surface': _surface,
    'form': _form,
    'box_edges': _box_edges,
    'hole': _hole,
    'valve': _valve,
    'loose_box': _loose_box,
    'spindle': _spindle,
    'loose_object': _loose_object,
    'person': _person,
    'person_palm': _person_palm,
}
