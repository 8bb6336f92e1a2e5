"""Which wrench components the policy takes as inputs: ranking by mutual information.

The second paper's input selection (Sec. 3, eq. 1): each component of the conditioned
wrench of the demonstrations is scored by its mutual information with their joint
positions, and the most informative ones are the inputs to train the policy on (`kroco
policy rank`; in the ball-in-box task torque x and y). `WRENCH_NAMES` names the six
components, in the order of a wrench row, as a policy's inputs are named.
"""

from __future__ import annotations

import numpy as np

WRENCH_NAMES = ('force.x', 'force.y', 'force.z', 'torque.x', 'torque.y', 'torque.z')


def mutual_information(x: np.ndarray, y: np.ndarray, bins: int = 16) -> float:
    """I(x; y) in nats from a 2-D histogram with equal-count bins (paper eq. 1)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if np.ptp(x) == 0 or np.ptp(y) == 0:
        return 0.0
    ex = np.unique(np.quantile(x, np.linspace(0, 1, bins + 1)))
    ey = np.unique(np.quantile(y, np.linspace(0, 1, bins + 1)))
    pxy, _, _ = np.histogram2d(x, y, bins=(ex, ey))
    pxy /= pxy.sum()
    px, py = pxy.sum(axis=1, keepdims=True), pxy.sum(axis=0, keepdims=True)
    nz = pxy > 0
    return float(np.sum(pxy[nz] * np.log(pxy[nz] / (px @ py)[nz])))


def rank_inputs(wrench: np.ndarray, joints: np.ndarray, bins: int = 16) -> np.ndarray:
    """Mean MI of each wrench component with the joint positions, averaged over the joints
    that move (a joint held still carries no information and would only scale all six)."""
    moving = [j for j in range(joints.shape[1]) if np.ptp(joints[:, j]) > 1e-6]
    return np.array(
        [
            np.mean([mutual_information(wrench[:, k], joints[:, j], bins) for j in moving])
            for k in range(wrench.shape[1])
        ]
    )
