"""The physics world both tasks simulate in: a headless PyBullet client with gravity and a
fixed time step (a whole number of them per sample), set up for bit-identical runs.

Same seed, fresh client, deterministic overlapping pairs: the same data, also across
processes (docs/simulation.md "Speed").
"""

from __future__ import annotations

import contextlib
import math
import os
import sys

import pybullet as pb
from pybullet_utils import bullet_client

GRAVITY = 9.81  # [m/s^2], along -z of the world


def new_client(physics_hz: float) -> bullet_client.BulletClient:
    """A fresh headless client stepping at `physics_hz`, one physics step per call."""
    with quiet_stdout():  # PyBullet's C code prints a banner line on connect
        c = bullet_client.BulletClient(connection_mode=pb.DIRECT)
    c.setGravity(0, 0, -GRAVITY)
    # Same seed, fresh client, deterministic pairs: bit-identical runs (docs/simulation.md).
    c.setPhysicsEngineParameter(
        fixedTimeStep=1.0 / physics_hz, numSubSteps=0, deterministicOverlappingPairs=1
    )
    return c


def physics_rate(rate_hz: float, physics_hz: float) -> tuple[float, int]:
    """The physics rate actually used and physics steps per sample: at least
    `physics_hz`, an integer multiple of the sample rate."""
    n = max(1, math.ceil(physics_hz / rate_hz - 1e-9))
    return rate_hz * n, n


@contextlib.contextmanager
def quiet_stdout():
    """Silence the process's standard output (file descriptor 1) for the block: PyBullet's
    C code writes there directly, past sys.stdout."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, fd)
    try:
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(null)
