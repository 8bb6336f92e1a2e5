"""The environments of the simulated teaching, built in PyBullet from their descriptions
in sim/scenes.yaml: the table, surfaces, blocks, pads, forms, box edges, loose objects
and a person's hand; holes (holes.py), heads on a spindle (spindles.py) and levers and
cranks (levers.py) have modules of their own.

The robot is created before any other body: `getContactPoints` reports friction as
acting on whichever body was created first, so the sensor's sum needs that order.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb
from pybullet_utils import bullet_client

from kroco_ros.core.geometry import axis_angle_quat, quat_mul

from ..robot import Panda
from .holes import build_hole
from .levers import build_crank, build_lever
from .motion import Frame
from .scenes import Environment, draw, load_scenes
from .spindles import build_spindle, build_valve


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


def _tilted(c, env, spec, rng):
    """A fixed flat board at an angle (the surface family): an upright wall, or an incline
    resting on the table. Its face's normal leans `tilt` from the vertical toward a table
    axis that points `facing` degrees off the direction to the robot base (of the four
    axes, one always does for a range 45 wide), so the face's own axes (across it, and up
    or down it) are the directions Bullet's friction keeps right (slides run along them,
    docs/simulation.md "Friction"). The teacher plans a press on a level table about the
    work point and `frame` lays it on the face (sim/teaching/motion.py Frame)."""
    tilt = float(np.radians(draw(rng, spec['tilt'])))
    mu = draw(rng, spec['friction'])
    length, width, thick = (float(v) for v in spec['size'])  # up the face, across, thick
    to_base = -env.centre[:2] / np.linalg.norm(env.centre[:2])
    lo, hi = np.radians(spec['facing'])
    axes = np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0], [0, -1.0, 0]])
    off = np.arccos(np.clip(axes[:, :2] @ to_base, -1.0, 1.0))
    a = axes[int(np.argmin(np.maximum(lo - off, off - hi)))]  # the axis within the range
    up = np.array([0.0, 0.0, 1.0])
    across = np.cross(up, a)
    normal = np.cos(tilt) * up + np.sin(tilt) * a
    slope_up = np.cross(normal, across)  # along the face, up it
    # The work point is above the table's work point: on a wall this high up its face, on
    # an incline half way up; the board's lower edge rests on the table.
    height = draw(rng, spec['height']) if 'height' in spec else length / 2 * np.sin(tilt)
    face = env.centre + up * height
    foot = face - slope_up * height / np.sin(tilt)
    orn = axis_angle_quat(across, tilt)
    box_centre = foot + slope_up * length / 2 - normal * thick / 2
    color = (0.3 + 0.5 * mu, 0.45, 0.7 - 0.4 * mu, 1)
    env.bodies['board'] = _box(
        c,
        (length / 2, width / 2, thick / 2),
        box_centre,
        friction=mu,
        color=color,
        orn=_board_orn(a, orn),
    )
    env.params.update(
        top=0.0,
        friction=mu,
        tilt=tilt,
        normal=normal,
        work_point=face,
        frame=Frame(orn, env.centre.copy(), face),
    )


def _board_orn(a: np.ndarray, tilt_orn: np.ndarray) -> np.ndarray:
    """The board's orientation: its box's x along the face's slope, z along the normal."""
    yaw = float(np.arctan2(a[1], a[0]))
    return quat_mul(tilt_orn, axis_angle_quat(np.array([0.0, 0.0, 1.0]), yaw))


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


def outline(radius: float, coeffs, n: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """A smooth closed convex curve about the origin, r(phi) = radius (1 + sum a_k cos(k
    phi + p_k)) for coeffs [(k, a_k, p_k)]: its points (n, 2) and outward unit normals,
    counter-clockwise."""
    phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    r = np.full_like(phi, radius)
    dr = np.zeros_like(phi)
    for k, a, ph in coeffs:
        r += radius * a * np.cos(k * phi + ph)
        dr -= radius * a * k * np.sin(k * phi + ph)
    pts = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
    tangent = np.column_stack(
        [dr * np.cos(phi) - r * np.sin(phi), dr * np.sin(phi) + r * np.cos(phi)]
    )
    normal = np.column_stack([tangent[:, 1], -tangent[:, 0]])
    return pts, normal / np.linalg.norm(normal, axis=1, keepdims=True)


def _convex(pts: np.ndarray) -> bool:
    """Whether a closed counter-clockwise polygon turns left at every vertex."""
    a, b = np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0)
    cross = (pts[:, 0] - a[:, 0]) * (b[:, 1] - pts[:, 1]) - (pts[:, 1] - a[:, 1]) * (
        b[:, 0] - pts[:, 0]
    )
    return bool(np.all(cross > 0.0))


def _free_form(c, env, spec, rng):
    """A block with a free-form outline (a smooth closed curve of the second to fourth
    harmonics, drawn, kept convex), extruded upright: one convex hull, so the side a tool
    follows has no seams (docs/simulation.md; never a compound shape)."""
    radius, h = draw(rng, spec['radius']), draw(rng, spec['height'])
    mu = float(spec['friction'])
    coeffs = [
        (k, draw(rng, spec['harmonics'][k - 2]), draw(rng, [0.0, 2 * np.pi])) for k in (2, 3, 4)
    ]
    pts, _ = outline(radius, coeffs)
    while not _convex(pts):  # too wavy for one hull: calmer, the same shape
        coeffs = [(k, 0.8 * a, ph) for k, a, ph in coeffs]
        pts, _ = outline(radius, coeffs)
    verts = [[x, y, z] for x, y in pts[::2] for z in (-h / 2, h / 2)]
    col = c.createCollisionShape(pb.GEOM_MESH, vertices=verts)
    vis = c.createVisualShape(
        pb.GEOM_MESH,
        vertices=verts,
        indices=_hull_faces(len(pts[::2])),
        rgbaColor=[0.6, 0.45, 0.3, 1],
    )
    b = c.createMultiBody(0, col, vis, list(env.centre + [0, 0, h / 2]))
    c.changeDynamics(b, -1, lateralFriction=mu)
    env.bodies['block'] = b
    env.params.update(radius=radius, height=h, top=h, friction=mu, harmonics=coeffs)


def _hull_faces(n: int) -> list[int]:
    """Triangles of an extruded polygon of n vertices stored (bottom, top) in turn: its
    sides, its bottom and its top (for the visual shape)."""
    out = []
    for i in range(n):
        j = (i + 1) % n
        b0, t0, b1, t1 = 2 * i, 2 * i + 1, 2 * j, 2 * j + 1
        out += [b0, b1, t1, b0, t1, t0]
    for i in range(1, n - 1):
        out += [0, 2 * (i + 1), 2 * i, 1, 2 * i + 1, 2 * (i + 1) + 1]
    return out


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


def check_plain_shapes(c) -> None:
    """Refuse a scene with a compound collision shape (a link with more than one collision
    shape). PyBullet applies a compound's friction correctly but `getContactPoints`
    reports it as acting on the compound, whatever the creation order, so its sign is
    wrong for the robot: a box pushed over a floor of two boxes (`createCollisionShapeArray`)
    measured +1.59 W of friction power on the box, on a plain box floor -1.59 W, the same
    motion in both (docs/simulation.md "Other PyBullet traps"). The wrist's contact sum
    would feel that friction pull along the motion (issue 19: the compound hole did
    +0.08..0.21 J of work on every insert)."""
    for i in range(c.getNumBodies()):
        b = c.getBodyUniqueId(i)
        for j in range(-1, c.getNumJoints(b)):
            if len(c.getCollisionShapeData(b, j)) > 1:
                raise ValueError(
                    f'body {b} link {j} has a compound collision shape: PyBullet reports its '
                    'friction with the wrong sign; build each piece as a link of its own'
                )


_BUILDERS = {
    'block': _block,
    'pad': _pad,
    'post': _post,
    'surface': _surface,
    'tilted': _tilted,
    'form': _form,
    'box_edges': _box_edges,
    'free_form': _free_form,
    'hole': build_hole,
    'valve': build_valve,
    'loose_box': _loose_box,
    'spindle': build_spindle,
    'lever': build_lever,
    'crank': build_crank,
    'loose_object': _loose_object,
    'person': _person,
    'person_palm': _person_palm,
}
