"""Safety limits of joint velocity commands, shared by the policy node and the simulator."""

from __future__ import annotations

import numpy as np


def limit_velocity(
    previous: np.ndarray, command: np.ndarray, v_max: float, a_max: float, dt: float
) -> np.ndarray:
    """`command` clipped to |v| <= v_max and moved from `previous` by at most a_max * dt.

    NaN entries count as zero (stop), never as a command.
    """
    cmd = np.clip(np.nan_to_num(np.asarray(command, dtype=float), nan=0.0), -v_max, v_max)
    step = a_max * dt
    return np.clip(cmd, previous - step, previous + step)
