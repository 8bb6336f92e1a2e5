"""The ball-in-box scene's parameters (sim/ballbox.yaml): the box, the ball, the arm's
limits and strategy joints, the rates and the sensor's bias and noise."""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from kroco_ros.core.validation import typed_record

from ..tools import sim_dir


@dataclass(frozen=True)
class BallBoxSpec:
    """The scene's parameters, named as in sim/ballbox.yaml (load_spec)."""

    inner: tuple[float, float, float]
    wall: float
    box_mass: float
    hole_width: float
    mount: float
    ball_radius: float
    ball_mass: float
    ball_friction: float
    ball_rolling_friction: float
    home: tuple[float, ...]
    strategy_joints: tuple[int, ...]
    joint_range: float
    velocity_limit: float
    acceleration_limit: float
    physics_hz: float
    sample_hz: float
    force_bias: float
    torque_bias: float
    force_noise: float
    torque_noise: float
    trained_starts: tuple[tuple[float, float], ...]
    #: 'corner': the paper's box, the hole in the +x wall next to the +y wall (the live
    #: scene's default); 'walls': the hole in the middle of the wall `hole_wall`, the floor
    #: a ramp down to it, so only where the ball rests says where the hole is (docs/policy.md)
    task: str = 'corner'
    hole_wall: int = 0  # 'walls': 0 +x, 1 +y, 2 -x, 3 -y
    walls_slope: float = 0.06  # [rad] 'walls': the floor's slope down to the hole's wall
    walls_hole_width: float = 0.06  # 'walls': the hole's width (its height: the box's)
    walls_mount: float = 0.32  # 'walls': box centre from the sensor (the hole clears the hand)

    @property
    def free_half(self) -> np.ndarray:
        """How far the ball centre can go from the box centre along x and y."""
        return np.array(self.inner[:2]) / 2 - self.ball_radius

    @property
    def box_com(self) -> np.ndarray:
        """The box's centre of mass in the sensor (hand) frame [m]."""
        return np.array([0.0, 0.0, self.mount])

    @property
    def box_inertia(self) -> np.ndarray:
        """The box's inertia about its centre of mass, box frame (a thin-walled box)."""
        return box_inertia(self.box_mass, self.inner, self.wall)

    def start_xy(self, fraction) -> np.ndarray:
        """A start position given as fractions of the free half-width, in metres."""
        return np.asarray(fraction, dtype=float) * self.free_half


def box_inertia(mass: float, inner, wall: float) -> np.ndarray:
    """Inertia of a closed thin-walled box of total `mass` (its six plates share it by area)."""
    lx, ly, lz = (np.asarray(inner, dtype=float) + wall) / 2  # half-sizes to the wall middles
    plates = [  # (area, axis normal to the plate, offset along it)
        (4 * ly * lz, 0, lx),
        (4 * lx * lz, 1, ly),
        (4 * lx * ly, 2, lz),
    ]
    total = 2 * sum(a for a, _, _ in plates)
    half = (lx, ly, lz)
    inertia = np.zeros(3)
    for area, n, d in plates:
        m = mass * area / total
        for i in range(3):
            # Each of the two plates: its own in-plane inertia plus the offset along n.
            others = [half[k] for k in range(3) if k not in (i, n)]
            if i == n:
                a, b = (half[k] for k in range(3) if k != n)
                inertia[i] += 2 * m * (a * a + b * b) / 3
            else:
                inertia[i] += 2 * m * (others[0] ** 2 / 3 + d * d)
    return np.diag(inertia)


@functools.cache
def load_spec(path: str | None = None) -> BallBoxSpec:
    """The scene from sim/ballbox.yaml (or `path`)."""
    p = Path(path) if path else sim_dir() / 'ballbox.yaml'
    d = yaml.safe_load(p.read_text())
    box, ball, arm = d['box'], d['ball'], d['arm']
    # The spec's fields by their names in the file's sections (ball_mass: ball.mass, ...).
    flat = {
        **d,
        **box,
        'box_mass': box['mass'],
        **{f'ball_{k}': v for k, v in ball.items()},
        **arm,
        'joint_range': arm['range'],
        **d['sensor'],
        **{f'walls_{k}': v for k, v in d.get('walls', {}).items()},
    }
    spec = typed_record(BallBoxSpec, flat)
    if spec.task == 'walls':  # its own hole and mount (sim/ballbox/walls.py: scene)
        spec = dataclasses.replace(spec, hole_width=spec.walls_hole_width, mount=spec.walls_mount)
    return spec
