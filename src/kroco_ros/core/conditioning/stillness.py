"""Stillness: the blocks of a wrench stream through which the tool was held still.

A still block's mean is one still pose for identifying a payload
(`kroco calibrate-payload`), and, while the tool is free, the residual the bias is
re-zeroed by (`rezero.py`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StillnessParams:
    """When the tool counts as still: over a block of `block_s`, its orientation stays
    within `max_angle_deg` of the block's first and the wrench's standard deviation per
    axis stays under `max_force_std` / `max_torque_std` (the teacher's hand shaking the
    tool or an accelerating payload shows there). Only the orientation is used of the
    pose: moving at constant orientation and speed changes no weight or bias either."""

    block_s: float = 0.5
    max_angle_deg: float = 2.0
    max_force_std: float = 0.5  # [N]
    max_torque_std: float = 0.05  # [Nm]

    def __post_init__(self) -> None:
        if not (self.block_s > 0 and self.max_angle_deg > 0):
            raise ValueError('stillness block_s and max_angle_deg must be positive')


@dataclass(frozen=True)
class StillBlock:
    start: float  # [s] first and last sample time
    end: float
    samples: int
    orientation: np.ndarray  # (4,) the block's first
    force: np.ndarray  # (3,) means over the block
    torque: np.ndarray  # (3,)


class StillnessDetector:
    """Cuts the stream into blocks and reports each block the tool was still through."""

    def __init__(self, params: StillnessParams = StillnessParams()):
        self.params = params
        self._cos_half = math.cos(math.radians(params.max_angle_deg) / 2)
        self._start()

    def _start(self, t=None, q=None) -> None:
        self._t0 = t
        self._q0 = q
        self._n = 0
        self._s = np.zeros(6)
        self._ss = np.zeros(6)
        self._t1 = t

    def push(self, t: float, force, torque, orientation) -> StillBlock | None:
        q = np.asarray(orientation, dtype=np.float64)
        # |<q0, q>| = cos(angle / 2): a block ends where the tool turned too far.
        if self._q0 is None or abs(float(q @ self._q0)) < self._cos_half * (
            np.linalg.norm(q) * np.linalg.norm(self._q0)
        ):
            self._start(t, q)
        w = np.concatenate([np.asarray(force, float), np.asarray(torque, float)])
        self._n += 1
        self._s += w
        self._ss += w * w
        self._t1 = t
        if t - self._t0 < self.params.block_s or self._n < 3:
            return None
        n = self._n
        mean = self._s / n
        std = np.sqrt(np.maximum(self._ss / n - mean * mean, 0.0))
        p = self.params
        block = None
        if np.all(std[:3] <= p.max_force_std) and np.all(std[3:] <= p.max_torque_std):
            block = StillBlock(self._t0, t, n, self._q0.copy(), mean[:3].copy(), mean[3:].copy())
        self._q0 = None
        return block


def still_blocks(t, force, torque, orientation, params: StillnessParams = StillnessParams()):
    """Every still block of a recorded stream (arrays), in order."""
    det = StillnessDetector(params)
    out = []
    for k in range(len(t)):
        b = det.push(float(t[k]), force[k], torque[k], orientation[k])
        if b is not None:
            out.append(b)
    return out


def merge_still_blocks(blocks: list[StillBlock], max_angle_deg: float = 2.0) -> list[StillBlock]:
    """Consecutive still blocks in one orientation as one pose (sample-weighted means)."""
    out: list[StillBlock] = []
    cos_half = math.cos(math.radians(max_angle_deg) / 2)
    for b in blocks:
        if out and abs(float(out[-1].orientation @ b.orientation)) >= cos_half:
            a = out[-1]
            n = a.samples + b.samples
            out[-1] = StillBlock(
                a.start,
                b.end,
                n,
                a.orientation,
                (a.force * a.samples + b.force * b.samples) / n,
                (a.torque * a.samples + b.torque * b.samples) / n,
            )
        else:
            out.append(b)
    return out
