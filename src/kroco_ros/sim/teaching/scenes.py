"""The scene description of the simulated teaching (sim/scenes.yaml, paper Fig. 8) and
what a built scene holds.

The world frame is the table's frame: the table top is z = 0 and every environment is
aligned with the table's axes. The robot base stands at the origin at a random yaw, so
motions along the table's axes are diagonal in the base frame (slides along the table's
axes keep Bullet's cone friction right: docs/simulation.md "Friction").
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import yaml
from pybullet_utils import bullet_client

from ..robot import Panda
from ..tools import Tool, sim_dir


@functools.cache
def load_scenes() -> dict:
    """The scene description, sim/scenes.yaml (read once)."""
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
    # The teaching-style families of this demonstration (dimension -> value, only the
    # dimensions that apply to its skill; sim/teaching/families.py).
    families: dict[str, str] = field(default_factory=dict)
    # The stream the families draw from: a plan draws what only a family needs (where a
    # search starts) from it, so its other draws are those of the same plan without it.
    family_rng: np.random.Generator | None = None
