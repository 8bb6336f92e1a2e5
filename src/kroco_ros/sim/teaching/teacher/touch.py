"""Touch: a slight contact on a surface, released almost at once."""

from __future__ import annotations

from ..motion import Plan
from .pressing import drawn_press, max_tilt


def plan_touch(scene, rng) -> Plan:
    # A slight contact: the force stays low and is released almost at once.
    return drawn_press(
        scene,
        rng,
        (3.0, 5.0),
        (0.05, 0.15),
        (0.05, 0.35),
        (0.01, 0.02),
        inside=0.006,
        tilt_max=max_tilt(scene),
    )
