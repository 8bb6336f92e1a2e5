"""Environments of the simulated teaching (paper Fig. 8), built from sim/scenes.yaml.

The world frame is the table's frame: the table top is z = 0 and every environment is
aligned with the table's axes. The robot base stands at the origin at a random yaw, so
motions along the table's axes are diagonal in the base frame (slides along the table's
axes keep Bullet's cone friction right: SIM_NOTES "Friction").

The robot is created before any other body: `getContactPoints` reports friction as
acting on whichever body was created first, so the sensor's sum needs that order.
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb
import yaml
from pybullet_utils import bullet_client

from .robot import Panda
from .tools import Tool, sim_dir

GRAVITY = 9.81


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


def new_client(physics_hz: float) -> bullet_client.BulletClient:
    with _quiet_stdout():  # PyBullet's C code prints a banner line on connect
        c = bullet_client.BulletClient(connection_mode=pb.DIRECT)
    c.setGravity(0, 0, -GRAVITY)
    # Same seed, fresh client, deterministic pairs: bit-identical runs (SIM_NOTES).
    c.setPhysicsEngineParameter(
        fixedTimeStep=1.0 / physics_hz, numSubSteps=0, deterministicOverlappingPairs=1
    )
    return c


@contextlib.contextmanager
def _quiet_stdout():
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, fd)
    try:
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(null)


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
    # Four walls and a floor: far below the 16 child shapes a compound keeps (SIM_NOTES).
    depth = draw(rng, spec['depth'])
    mu = float(spec['friction'])
    env.params.update(depth=depth, clearance=float(spec['clearance']), friction=mu)
    env.params['pending'] = True  # the hole's width depends on the peg: see make_hole


def make_hole(c, env: Environment, peg_half_width: float) -> None:
    depth = env.params['depth']
    a = peg_half_width + env.params['clearance']  # half width of the square hole
    wall = 0.04
    outer = a + wall
    floor = 0.01
    top = floor + depth
    halves, poss = [], []
    halves.append((outer, outer, floor / 2))
    poss.append((0, 0, floor / 2))
    for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        if sx:
            halves.append((wall / 2, outer, depth / 2))
            poss.append((sx * (a + wall / 2), 0, floor + depth / 2))
        else:
            halves.append((a, wall / 2, depth / 2))
            poss.append((0, sy * (a + wall / 2), floor + depth / 2))
    col = c.createCollisionShapeArray(
        [pb.GEOM_BOX] * 5,
        halfExtents=[list(h) for h in halves],
        collisionFramePositions=[list(p) for p in poss],
    )
    vis = c.createVisualShapeArray(
        [pb.GEOM_BOX] * 5,
        halfExtents=[list(h) for h in halves],
        visualFramePositions=[list(p) for p in poss],
    )
    b = c.createMultiBody(0, col, vis, list(env.centre))
    c.changeDynamics(b, -1, lateralFriction=env.params['friction'])
    env.bodies['hole'] = b
    env.params.update(half_width=a, top=top, bottom=floor)
    env.params.pop('pending', None)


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
    b = c.createMultiBody(
        0,
        post,
        post_vis,
        list(env.centre + [0, 0, h / 2]),
        linkMasses=[0.2],
        linkCollisionShapeIndices=[knob],
        linkVisualShapeIndices=[knob_vis],
        linkPositions=[[0, 0, h / 2 + kz / 2]],
        linkOrientations=[[0, 0, 0, 1]],
        linkInertialFramePositions=[[0, 0, 0]],
        linkInertialFrameOrientations=[[0, 0, 0, 1]],
        linkParentIndices=[0],
        linkJointTypes=[pb.JOINT_REVOLUTE],
        linkJointAxis=[[0, 0, 1]],
    )
    c.changeDynamics(b, 0, lateralFriction=1.0, linearDamping=0, angularDamping=0)
    # Coulomb friction of the spindle: a velocity motor held at zero with a torque limit.
    c.setJointMotorControl2(b, 0, pb.VELOCITY_CONTROL, targetVelocity=0, force=friction)
    env.bodies['valve'] = b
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
}
