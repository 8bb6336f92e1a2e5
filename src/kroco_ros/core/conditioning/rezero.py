"""Re-zeroing the bias whenever the tool is still and free.

A bias drifts. While the tool is held still and nothing touches it, the compensated
wrench should read zero: what it reads instead, if small enough to be no contact, is the
bias's drift, fixed to the sensor. So the still block's residual, turned into the tool
frame, joins the bias from the next sample on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import quat_to_matrix
from .stillness import StillnessDetector, StillnessParams


@dataclass(frozen=True)
class RezeroParams:
    """Re-zero the bias whenever the tool is still and free: a still block whose
    compensated wrench is under `max_force` / `max_torque` (so it is no contact) moves
    the bias by that residual. Off when `enabled` is false."""

    enabled: bool = False
    stillness: StillnessParams = field(default_factory=StillnessParams)
    max_force: float = 1.0  # [N] a larger residual is taken for a contact, never zeroed
    max_torque: float = 0.1  # [Nm]


class BiasRezero:
    """Watches a compensated wrench stream for still, free blocks."""

    def __init__(self, params: RezeroParams):
        self.params = params
        self.stillness = StillnessDetector(params.stillness)

    def push(self, t: float, force, torque, orientation) -> tuple[np.ndarray, np.ndarray] | None:
        """The residual (force, torque) in the tool frame, to add to the bias, when a
        still, free block ends at this sample; else None."""
        block = self.stillness.push(t, force, torque, orientation)
        if block is None:
            return None
        r = self.params
        if np.linalg.norm(block.force) > r.max_force or np.linalg.norm(block.torque) > r.max_torque:
            return None
        R = quat_to_matrix(block.orientation)
        return R.T @ block.force, R.T @ block.torque
