"""The measurements skill instances are read with: where the contact is, a force plateau,
a principal direction, a frame from two directions. Pure numpy, on the 50 Hz grid
extract.py resamples every window onto (so 1 kHz and 50 Hz windows read alike)."""

from __future__ import annotations

import numpy as np

#: Grid rate every window is resampled onto before it is read [Hz] (the features' too).
RATE_HZ = 50.0
#: A force [N] / moment [Nm] above these is contact, below it sensor noise and the tool's
#: own inertia in free motion (a strain-gauge wrist sensor's bias is about 0.3 N, a
#: Franka's estimated wrench 0.3-1 N; the segmenter's thresholds are 2 N / 0.3 Nm).
F_CONTACT = 1.5
M_CONTACT = 0.25
#: The tool moves when faster than this [m/s]; turns when faster than this [rad/s].
V_MOVE = 0.005
W_TURN = 0.05
#: A plateau: the force stays within this fraction of one level ...
PLATEAU_TOL = 0.10
#: ... for at least this long [s], and drifts by less than half the band over it.
MIN_HOLD_S = 0.25


def smooth(x: np.ndarray, k: int = 5) -> np.ndarray:
    """Running mean over k samples along axis 0 (edges: the mean of what is there)."""
    x = np.asarray(x, dtype=np.float64)
    if len(x) < 2 or k < 2:
        return x.copy()
    pad = k // 2
    c = np.cumsum(np.concatenate([np.zeros((1, *x.shape[1:])), x]), axis=0)
    idx = np.arange(len(x))
    lo, hi = np.clip(idx - pad, 0, len(x)), np.clip(idx + pad + 1, 0, len(x))
    n = (hi - lo).reshape(-1, *([1] * (x.ndim - 1)))
    return (c[hi] - c[lo]) / n


def running_median(x: np.ndarray, k: int = 5) -> np.ndarray:
    """Running median of a 1-D signal over k samples (edges shortened): kills single-sample
    spikes without moving a step."""
    x = np.asarray(x, dtype=np.float64)
    n, pad = len(x), k // 2
    if n <= 2 or k < 3:
        return x.copy()
    padded = np.concatenate([np.full(pad, x[0]), x, np.full(pad, x[-1])])
    win = np.lib.stride_tricks.sliding_window_view(padded, k)
    return np.median(win, axis=1)


def velocity(p: np.ndarray, dt: float) -> np.ndarray:
    """Velocity (K, 3) of positions (K, 3) on a grid of step dt, smoothed over 5 samples
    (0.1 s at 50 Hz: above a hand's tremor, below a skill's motions)."""
    if len(p) < 2:
        return np.zeros_like(p)
    return np.gradient(smooth(p), dt, axis=0)


def longest_run(mask: np.ndarray) -> tuple[int, int]:
    """(start, stop) of the longest run of True in a 1-D mask; (0, 0) when there is none."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.diff(m.astype(np.int8))
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    if len(starts) == 0:
        return 0, 0
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k])


def plateau(s: np.ndarray, dt: float, floor: float = F_CONTACT) -> tuple[float, float, int, int]:
    """The settled part of a force signal s (K,) [N]: the longest stretch that stays within
    PLATEAU_TOL of one level (its median), above `floor`, for at least MIN_HOLD_S and with
    a drift (linear trend over the stretch) below half the band. Returns (level, hold_s,
    start, stop); (NaN, NaN, 0, 0) when the force never settles.

    Every level between the 20th percentile and the maximum of the samples above the floor
    is tried, so an impact spike or a ramp does not pull the level off the hold."""
    nan = (float('nan'), float('nan'), 0, 0)
    s = running_median(np.asarray(s, dtype=np.float64))
    above = s[s > floor]
    if len(above) < 3:
        return nan
    levels = np.unique(np.quantile(above, np.linspace(0.2, 1.0, 41)))
    inside = np.abs(s[None, :] - levels[:, None]) <= PLATEAU_TOL * levels[:, None]
    runs = [longest_run(row) for row in inside]
    best = max(range(len(levels)), key=lambda i: (runs[i][1] - runs[i][0], levels[i]))
    a, b = runs[best]
    level = float(np.median(s[a:b]))
    a, b = longest_run(np.abs(s - level) <= PLATEAU_TOL * level)
    if b - a < 3:
        return nan
    level = float(np.median(s[a:b]))
    hold = (b - a) * dt
    t = np.arange(b - a) * dt
    drift = abs(float(np.polyfit(t, s[a:b], 1)[0])) * hold
    if hold < MIN_HOLD_S or drift > PLATEAU_TOL * level:
        return nan
    return level, hold, a, b


#: A circle is read from a path only if it sweeps at least this [rad], nine in ten points
#: lie within this fraction of the radius of it, the radius is at least MIN_RADIUS_M and the
#: arc at least MIN_ARC_M long (a hand held still jitters round millimetre circles).
MIN_SWEEP_RAD = 0.2
CIRCLE_TOL = 0.1
MIN_RADIUS_M = 0.01
MIN_ARC_M = 0.02


def circle(p: np.ndarray) -> tuple[np.ndarray, float, np.ndarray] | None:
    """The arc points (K, 3) go round, if they do: (axis, swept angle [rad], centre),
    the axis right-handed with the sweep (positive). None for a path that is no arc: too
    short a sweep, too small a radius, or points off the best circle. A plane fit (the
    least principal direction), then Kasa's algebraic circle fit in it."""
    if len(p) < 5:
        return None
    mean = p.mean(axis=0)
    c = p - mean
    _, vecs = np.linalg.eigh(c.T @ c)
    e1, e2 = vecs[:, 2], vecs[:, 1]
    x, y = c @ e1, c @ e2
    A = np.column_stack([x, y, np.ones_like(x)])
    sol, *_ = np.linalg.lstsq(A, x * x + y * y, rcond=None)
    cx, cy = sol[0] / 2, sol[1] / 2
    radius2 = sol[2] + cx * cx + cy * cy
    if radius2 <= MIN_RADIUS_M**2:
        return None
    radius = float(np.sqrt(radius2))
    off = np.abs(np.hypot(x - cx, y - cy) - radius)
    if np.quantile(off, 0.9) > CIRCLE_TOL * radius:
        return None
    turned = np.unwrap(np.arctan2(y - cy, x - cx))
    sweep = float(turned[-1] - turned[0])
    if abs(sweep) < MIN_SWEEP_RAD or abs(sweep) * radius < MIN_ARC_M:
        return None
    axis = np.cross(e1, e2)
    axis = axis / np.linalg.norm(axis)
    if sweep < 0:
        axis, sweep = -axis, -sweep
    return axis, sweep, mean + cx * e1 + cy * e2


def unit(v: np.ndarray, min_norm: float = 1e-12) -> np.ndarray:
    """v / |v|, or zeros when |v| <= min_norm."""
    v = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(v))
    return v / n if n > min_norm else np.zeros_like(v)


def principal(p: np.ndarray) -> tuple[np.ndarray, float]:
    """The principal direction of points (K, 3) (first principal component) and the
    points' extent along it [m] (max - min of the projections). Signed so the first point
    that lies a quarter of the extent from the start is ahead: the way the motion began."""
    if len(p) < 2:
        return np.zeros(3), 0.0
    c = p - p.mean(axis=0)
    _, vecs = np.linalg.eigh(c.T @ c)
    d = vecs[:, -1]
    x = (p - p[0]) @ d
    extent = float(x.max() - x.min())
    far = np.flatnonzero(np.abs(x) >= 0.25 * extent)
    if len(far) and x[far[0]] < 0:
        d = -d
    return d, extent


def across(z: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to unit z (the base x, else y, made perpendicular)."""
    for e in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        x = e - (e @ z) * z
        if np.linalg.norm(x) > 0.3:
            return unit(x)
    return np.array([0.0, 0.0, 1.0])  # z is zero


def frame(z: np.ndarray, x_hint: np.ndarray) -> np.ndarray:
    """A right-handed rotation matrix with columns x, y, z: z as given (unit, or zeros for
    the base frame's), x along x_hint made perpendicular to z (else any x across z)."""
    z = unit(z)
    if not z.any():
        z = np.array([0.0, 0.0, 1.0])
    x = x_hint - (x_hint @ z) * z
    x = unit(x) if np.linalg.norm(x) > 0.1 else across(z)
    return np.column_stack([x, np.cross(z, x), z])


def thin(n: int, most: int) -> np.ndarray:
    """At most `most` indices of range(n), evenly spread, first and last kept."""
    if n <= most:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, most)).astype(int))
