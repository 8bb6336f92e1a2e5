"""The planning building blocks the skills' plans share: random draws, the hand's yaw
(comfortable, or square to the table's axes), where the teacher starts from, the table's
axes, and the guarded descent onto a surface.

All positions are in the world (table) frame; `scene.env` says where things are.
"""

from __future__ import annotations

import numpy as np

from ..motion import APPROACH, Key, move

UP = np.array([0.0, 0.0, 1.0])
DOWN = -UP
INSIDE = 0.02  # how far beyond a surface the teacher aims when pressing [m]


def uniform(rng, lo, hi) -> float:
    """A number drawn uniformly from [lo, hi)."""
    return float(rng.uniform(lo, hi))


def hand_yaw(scene, rng, spread=0.4) -> float:
    # Near the yaw of the robot's rest posture, so the wrist stays comfortable.
    return scene.base_yaw + uniform(rng, -spread, spread)


def start_key(rng, above: np.ndarray, orn, opening=None) -> Key:
    # The teacher comes from any side, steeply or from up to 12 cm away.
    az, r = uniform(rng, 0, 2 * np.pi), uniform(rng, 0.0, 0.12)
    off = np.array([r * np.cos(az), r * np.sin(az), uniform(rng, 0.08, 0.16)])
    return Key(above + off, orn, opening=opening)


def table_axis(rng) -> np.ndarray:
    """A direction along one of the table's axes (slides stay on them: docs/simulation.md)."""
    k = int(rng.integers(4))
    return np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]][k], dtype=float)


def guarded_descent(scene, point, orn, start: Key, pre_h, first, approach_s, speed, give=0.0):
    """Free motion from `start` to `pre_h` above `point`, then down at `speed` until just
    past the surface, where the spring pushes with `first` (plus what a compliant
    surface gives). The two phases, the key at touchdown and how far past it aims."""
    pre = Key(point + pre_h * UP, orn)
    reach = 1.5 * first / scene.robot.gains.k_lin + 0.002 + first * give
    touchdown = Key(point + reach * DOWN, orn, push_dir=DOWN, push_force=first)
    phases = [
        move(APPROACH, start, pre, approach_s),
        move(
            APPROACH,
            pre.but(push_dir=DOWN, push_force=first),
            touchdown,
            (pre_h + reach) / speed,
            linear=True,
        ),
    ]
    return phases, touchdown, reach


def square_yaw(scene, rng) -> float:
    """A hand yaw that keeps a square tool aligned with the table's axes, near the
    comfortable yaw."""
    y = scene.base_yaw
    return float(np.round(y / (np.pi / 2)) * (np.pi / 2))
