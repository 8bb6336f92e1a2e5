"""Checks the simulator's tests share."""

from __future__ import annotations

import numpy as np

from kroco_ros.core.recognition.segmentation import segment_indices
from kroco_ros.sim.teaching.scenes import load_scenes


def one_window(d, x, seed: int = 0, cover: float = 0.6) -> tuple[int, int]:
    """The demonstration `d` (its recorded streams `x`), with the simulator's sensor bias
    and noise drawn from `seed`, segments into exactly one contact window, inside the
    teacher's ground truth and covering at least `cover` of it; its (first, end) rows."""
    s = load_scenes()['sensor']
    rng = np.random.default_rng(seed)
    n = len(x['t'])
    f = x['force'] + rng.normal(0, s['force_bias'], 3) + rng.normal(0, s['force_noise'], (n, 3))
    m = x['torque'] + rng.normal(0, s['torque_bias'], 3) + rng.normal(0, s['torque_noise'], (n, 3))
    windows = segment_indices(x['t'], f, m)
    assert len(windows) == 1, [(x['t'][a], x['t'][b - 1]) for a, b in windows]
    a, b = windows[0]
    ann = d.annotation()
    assert ann.start - 0.02 <= x['t'][a] and x['t'][b - 1] <= ann.end + 0.02
    assert (x['t'][b - 1] - x['t'][a]) > cover * (ann.end - ann.start)
    return a, b
