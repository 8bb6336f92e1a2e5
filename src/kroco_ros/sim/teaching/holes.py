"""Holes for the insert skill: four walls and a floor in one compound body, sized to the
grasped peg once the tool is known, in a fixed block or in a carriage on a rail.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from ..tools import Tool
from .scenes import Environment, draw


def build_hole(c, env, spec, rng):
    """The hole's depth, clearance and friction (and its rail's) drawn from `spec`; the
    body waits for the peg (make_hole)."""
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
