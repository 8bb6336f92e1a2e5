"""Synthetic contact windows and a small model for the classifier's tests (core, ROS and
process tiers alike), and collecting a classifier's receipts."""

from __future__ import annotations

import threading

import numpy as np

from kroco_ros.core.recognition.features import extract_many
from kroco_ros.core.recognition.model import SkillModel
from kroco_ros.core.recognition.prefix import Prefixes
from kroco_ros.core.recognition.receipt import REFUSED, STORED
from kroco_ros.core.samples import Samples

T0 = 1_765_000_000.0


def synthetic_window(kind: str, rng, t0=T0, rate=200.0, dur=None):
    """A press (force, no motion) or a slide (force and friction while moving)."""
    dur = dur if dur is not None else rng.uniform(1.0, 2.0)
    t = np.arange(0, dur, 1 / rate)
    n = len(t)
    fn = rng.uniform(5, 15) * np.sin(np.pi * t / dur) ** 0.3
    pos = np.zeros((n, 3))
    force = np.zeros((n, 3))
    force[:, 2] = fn + rng.normal(0, 0.05, n)
    if kind in ('press_and_slide', 'contour'):
        v = rng.uniform(0.03, 0.08)
        pos[:, 0] = v * t
        force[:, 0] = -0.4 * fn
    if kind == 'contour':
        pos[:, 1] = 0.05 * np.sin(2 * np.pi * t / dur)
    pos += rng.normal(0, 1e-5, (n, 3))
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    grip = np.linspace(0, 1, n)
    return Samples(
        t0 + t, pos, q, force, rng.normal(0, 0.01, (n, 3)), grip, np.full(n, -1, np.int8)
    )


def press_slide_model(rng, pairs: int, prefixes: bool = False, **kw) -> SkillModel:
    """A small model for the tests: `pairs` presses and as many slides drawn from `rng`;
    with `prefixes`, also early recognition's (core/recognition/prefix.py)."""
    kinds = ['press', 'press_and_slide'] * pairs
    windows = [synthetic_window(k, rng) for k in kinds]
    model = SkillModel(C=100, **kw).fit(extract_many(windows), kinds)
    if prefixes:
        model._with_prefixes(Prefixes.of(windows, kinds))
    return model


def receipts(c, items, every=None):
    """Submit (window_id, skill, stamp) corrections to classifier `c`; the first receipt
    of each (stored or refused), in the order they came. `every`, a list, also gets the
    later ones (in model, retraining failed) as they come."""
    got, done = [], threading.Event()

    def reply(r):
        if every is not None:
            every.append(r)
        if r.status in (REFUSED, STORED):
            got.append(r)
            if len(got) == len(items):
                done.set()

    for wid, skill, stamp in items:
        c.submit(wid, skill, stamp, reply)
    assert done.wait(30)
    return got
