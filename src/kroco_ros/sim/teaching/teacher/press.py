"""Press: a force built up on a surface, held and released."""

from __future__ import annotations

from ..motion import Plan
from .pressing import drawn_press, max_tilt


def plan_press(scene, rng) -> Plan:
    # A desired force level, built up, held and released.
    return drawn_press(
        scene, rng, (8.0, 25.0), (0.3, 0.8), (0.8, 2.5), (0.01, 0.025), tilt_max=max_tilt(scene)
    )
