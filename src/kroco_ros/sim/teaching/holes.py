"""Holes for the insert skill: four walls (or twelve staves) and a floor, each a plain box
link of one body, sized to the grasped peg once the tool is known, in a fixed block or in
a carriage on a rail.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from ..tools import Tool
from .scenes import Environment, draw


def build_hole(c, env, spec, rng):
    """The hole's depth, clearance and friction (and its rail's) drawn from `spec`; the
    body waits for the peg (make_hole)."""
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
    """The hole's boxes (half extents, positions, orientations), the floor first, of a
    hole of half widths ax, ay (shape 'square'/'slot') or inner radius ax ('round': 12
    staves)."""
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
    mu = env.params['friction']
    rail = 'rail_friction' in env.params
    b = _hole_body(c, env, halves, poss, orns, lift, env.params['mass'] if rail else None)
    for j in range(-1, c.getNumJoints(b)):
        c.changeDynamics(b, j, lateralFriction=mu, linearDamping=0, angularDamping=0)
    if rail:
        # Coulomb friction of the rail: a velocity motor held at zero with a force limit.
        c.setJointMotorControl2(
            b, 0, pb.VELOCITY_CONTROL, targetVelocity=0, force=env.params['rail_friction']
        )
    env.bodies['hole'] = b
    env.params.update(half_width=ax, half_widths=(ax, ay), top=lift + floor + depth)
    env.params['bottom'] = lift + floor
    env.params.pop('pending', None)


def _hole_body(c, env: Environment, halves, poss, orns, lift: float, mass: float | None) -> int:
    """One multibody whose floor and walls are separate links, each a plain box: the floor
    is the base (a fixed block) or link 0 (a carriage of `mass` on a prismatic rail, the
    base), the walls are fixed to it. No compound collision shape: PyBullet reports the
    friction on a compound shape's contacts with the wrong sign for the other body
    (measured, docs/simulation.md "Other PyBullet traps"), and the wrist's contact sum would
    feel the walls' friction pull the peg along its motion."""
    col = [c.createCollisionShape(pb.GEOM_BOX, halfExtents=list(h)) for h in halves]
    vis = [c.createVisualShape(pb.GEOM_BOX, halfExtents=list(h)) for h in halves]
    floor = np.asarray(poss[0], dtype=float)
    rel = [list(np.asarray(p, dtype=float) - floor) for p in poss[1:]]
    walls = len(halves) - 1
    if mass is None:  # a fixed block: the floor is the base, the walls links on it
        return c.createMultiBody(
            0,
            col[0],
            vis[0],
            list(env.centre + floor),
            linkMasses=[0.0] * walls,
            linkCollisionShapeIndices=col[1:],
            linkVisualShapeIndices=vis[1:],
            linkPositions=rel,
            linkOrientations=[list(o) for o in orns[1:]],
            linkInertialFramePositions=[[0, 0, 0]] * walls,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * walls,
            linkParentIndices=[0] * walls,
            linkJointTypes=[pb.JOINT_FIXED] * walls,
            linkJointAxis=[[0, 0, 1]] * walls,
        )
    # A carriage on a rail: the rail is the base, the floor link 0 on a prismatic joint,
    # the walls links fixed to it; the carriage's mass shared by volume.
    volume = np.array([np.prod(h) for h in halves])
    masses = list(mass * volume / volume.sum())
    rail = c.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.15, 0.15, lift / 2])
    return c.createMultiBody(
        0,
        rail,
        -1,
        list(env.centre + [0, 0, lift / 2]),
        linkMasses=masses,
        linkCollisionShapeIndices=col,
        linkVisualShapeIndices=vis,
        linkPositions=[list(floor + [0, 0, lift / 2])] + rel,
        linkOrientations=[list(o) for o in orns],
        linkInertialFramePositions=[[0, 0, 0]] * (walls + 1),
        linkInertialFrameOrientations=[[0, 0, 0, 1]] * (walls + 1),
        linkParentIndices=[0] + [1] * walls,
        linkJointTypes=[pb.JOINT_PRISMATIC] + [pb.JOINT_FIXED] * walls,
        linkJointAxis=[list(env.params['rail_axis'])] + [[0, 0, 1]] * walls,
    )
