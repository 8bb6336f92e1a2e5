"""Press and slide: a normal force kept while sliding on a surface along the table's axes,
on a path of one of `PATH_SHAPES` (a stroke, back and forth, round a corner, a zigzag)."""

from __future__ import annotations

import numpy as np

from ..motion import Plan
from .pressing import drawn_press
from .primitives import UP, table_axis, uniform

PATH_SHAPES = ('stroke', 'back_and_forth', 'corner', 'zigzag')


def _slide_path(rng, shape: str) -> list[np.ndarray]:
    """The legs of a slide (displacements along the table's axes, docs/simulation.md)."""
    u = table_axis(rng)
    v = np.cross(UP, u) * (1 if rng.random() < 0.5 else -1)
    length = uniform(rng, 0.08, 0.18)
    if shape == 'stroke':
        return [u * length]
    if shape == 'back_and_forth':
        return [u * length, -u * length * uniform(rng, 0.6, 1.0)]
    if shape == 'corner':  # along one axis, then round a corner along the other
        return [u * uniform(rng, 0.06, 0.12), v * uniform(rng, 0.06, 0.12)]
    # zigzag: strokes along u, stepping sideways in between (wiping a strip)
    legs, step = [], uniform(rng, 0.02, 0.035)
    for k in range(int(rng.integers(3, 5))):
        legs.append(u * uniform(rng, 0.06, 0.1) * (1 if k % 2 == 0 else -1))
        legs.append(v * step)
    return legs[:-1]


def plan_press_and_slide(scene, rng) -> Plan:
    # A normal force kept while sliding along the surface (polishing, wiping).
    shape = PATH_SHAPES[int(rng.integers(len(PATH_SHAPES)))]
    strokes = _slide_path(rng, shape)
    plan = drawn_press(
        scene, rng, (5.0, 15.0), (0.2, 0.5), (0.1, 0.4), (0.01, 0.025), slide=strokes, tilt_max=0.15
    )
    plan.info['path_shape'] = shape
    return plan
