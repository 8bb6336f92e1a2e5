"""The ball-in-box task where the forces carry the information (issue 24, docs/policy.md):
the hole in the middle of one of the four walls, which one varying per scene, and the
floor a ramp sloping down to that wall.

Why a ramp: the hole's wall cannot be felt, but where the ball rests can (the wrist torques
are its weight's moment), and the ramp makes the ball come to rest against the hole's wall,
somewhere along it. So the forces say which wall the hole is in (the ball's side) and on
which side of the hole the ball lies (its place along that wall), and nothing else does:
a controller that senses nothing has to guess among eight cases (four walls, two sides).
The ramp also keeps the ball pressed to that wall while it is rolled along it, so it drops
out when it reaches the hole.

Geometry in the box frame, first with the hole in the +x wall, then turned about the box's
z by `hole_wall` quarter turns (the box is square inside). The ramp is a plate above the
bottom, its top surface at the bottom next to the hole's wall and rising away from it; it is
a collision shape of the box link, whose mass and inertia stay the spec's (a light insert).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .spec import BallBoxSpec


def scene(spec: BallBoxSpec, hole_wall: int) -> BallBoxSpec:
    """The `walls` task with the hole in wall `hole_wall` (0 +x, 1 +y, 2 -x, 3 -y), its
    hole width and mount from the spec's `walls` section."""
    return dataclasses.replace(
        spec,
        task='walls',
        hole_wall=int(hole_wall) % 4,
        hole_width=spec.walls_hole_width,
        mount=spec.walls_mount,
    )


def turn(spec: BallBoxSpec) -> np.ndarray:
    """(3, 3): the canonical frame (hole in +x) to the box frame, `hole_wall` quarter turns."""
    a = spec.hole_wall * np.pi / 2
    c, s = round(np.cos(a)), round(np.sin(a))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def hole_direction(spec: BallBoxSpec) -> np.ndarray:
    """(2,) unit vector in the box frame from the centre toward the hole's wall."""
    return turn(spec)[:2, 0]


def plates(spec: BallBoxSpec) -> list[tuple[np.ndarray, tuple, tuple]]:
    """(centre, half-size, rpy) of each plate in the box frame."""
    lx, ly, lz = (v / 2 for v in spec.inner)
    t, hw, s = spec.wall, spec.hole_width, spec.walls_slope
    side = (ly - hw / 2) / 2  # half-length of each part of the holed wall
    flat = [  # canonical frame, axis-aligned
        ((0, 0, -lz - t / 2), (lx + t, ly + t, t / 2)),  # bottom
        ((0, 0, lz + t / 2), (lx + t, ly + t, t / 2)),  # lid
        ((-lx - t / 2, 0, 0), (t / 2, ly + t, lz)),  # the wall opposite the hole
        ((0, -ly - t / 2, 0), (lx, t / 2, lz)),
        ((0, ly + t / 2, 0), (lx, t / 2, lz)),
        ((lx + t / 2, -(hw / 2 + side), 0), (t / 2, side, lz)),  # the hole's wall, both
        ((lx + t / 2, hw / 2 + side, 0), (t / 2, side, lz)),  # sides of the hole
    ]
    R = turn(spec)
    yaw = spec.hole_wall * np.pi / 2
    out = [(R @ np.array(c, float), h, (0.0, 0.0, yaw)) for c, h in flat]
    # The ramp: its top surface through (x, -lz + (lx - x) tan s), normal (sin s, 0, cos s).
    normal = np.array([np.sin(s), 0.0, np.cos(s)])
    centre = np.array([0.0, 0.0, -lz + lx * np.tan(s)]) - t / 2 * normal
    out.append((R @ centre, (lx / np.cos(s), ly, t / 2), (0.0, s, yaw)))
    return out


def rest_height(spec: BallBoxSpec, xy) -> float:
    """The ball centre's height (box z) resting on the ramp at box-frame `xy`."""
    lx, lz = spec.inner[0] / 2, spec.inner[2] / 2
    x = float(turn(spec)[:2, 0] @ np.asarray(xy, float))  # along the canonical x
    return -lz + (lx - x) * np.tan(spec.walls_slope) + spec.ball_radius / np.cos(spec.walls_slope)


def start_xy(spec: BallBoxSpec, along: float, across: float = 0.0) -> np.ndarray:
    """A start in the box frame from fractions of the free half-width: `along` the hole's
    wall (its sign: which side of the hole) and `across` it (+1 at the hole's wall)."""
    return turn(spec)[:2, :2] @ (np.array([across, along]) * spec.free_half)


def scene_starts(n: int, rng: np.random.Generator) -> list[tuple[int, float, float]]:
    """`n` untrained scenes (hole wall, along, across): any wall, the ball anywhere except
    in line with the hole (0.45 of the free half-width each side), where it rolls out by
    itself, and in the corners (beyond 0.8), where it rests against two walls at once and
    which of them the ramp leads to cannot be felt."""
    out = []
    for _ in range(n):
        along = rng.uniform(0.45, 0.8) * rng.choice([-1.0, 1.0])
        out.append((int(rng.integers(4)), float(along), float(rng.uniform(-0.9, 0.9))))
    return out


TRAINED = tuple((w, a, 0.0) for w in range(4) for a in (-0.8, -0.62, -0.45, 0.45, 0.62, 0.8))
"""The trained scenes: each wall, the ball at six places along it."""
