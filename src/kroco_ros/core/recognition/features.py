"""The 30 contact features of the paper's Table I (Sec. IV-C), computed on one contact window.

Every window is first resampled onto a fixed 50 Hz time grid (`RESAMPLE_HZ`) by averaging
the samples that fall in each 20 ms bin. That makes the features independent of the sensor
rate (a model trained on 50 Hz KROCO-layout data labels live 1 kHz windows), low-passes the
sensor noise before anything is differentiated, and bounds the cost of a long 1 kHz window.
All times and durations are in seconds, never in samples.

Every feature is built from norms, dot products, traces and geodesic angles of vectors in
the base frame, so rotating and translating the base frame changes none of them. Where
Table I is ambiguous or wrong as printed, the physically meaningful reading is used; each
such choice is marked "Table I:" at the line that implements it and listed in
docs/recognition.md.
"""

from __future__ import annotations

import math

import numpy as np

from ..samples import Samples, resample_arrays

#: Rate of the grid every window is resampled onto before the features are computed [Hz].
RESAMPLE_HZ = 50.0
#: Version of the feature definitions; a saved model records it and is refused on a mismatch.
FEATURES_VERSION = 3  # 2: angular path length with a noise dead band (IDs 2, 4, 27); 3: 30-32

#: Feature names: 0-29 in the order of Table I, then 30-32, the project's own (below).
FEATURE_NAMES: tuple[str, ...] = (
    'duration',  # 0
    'path_length_p',  # 1
    'path_length_o',  # 2
    'path_length_ratio_p',  # 3
    'path_length_ratio_o',  # 4
    'distance_p',  # 5
    'distance_o',  # 6
    'time_to_max_v',  # 7   linear velocity p-dot
    'time_to_max_w',  # 8   angular velocity o-dot
    'time_to_max_f',  # 9
    'time_to_max_m',  # 10
    'mean_abs_v',  # 11
    'mean_abs_w',  # 12
    'mean_abs_f',  # 13
    'mean_abs_m',  # 14
    'normalized_sum_f',  # 15
    'normalized_sum_m',  # 16
    'work_linear',  # 17  (p-dot, f)
    'work_angular',  # 18  (o-dot, m)
    'mean_power_linear',  # 19
    'mean_power_angular',  # 20
    'zero_power_crossings',  # 21
    'regression_r2_linear',  # 22  f as a linear function of p-dot
    'regression_r2_angular',  # 23  m as a linear function of o-dot
    'position_linearity',  # 24
    'position_planarity',  # 25
    'relative_spatial_variance_p',  # 26
    'relative_spatial_variance_o',  # 27
    'relative_wrench_variance_f',  # 28
    'relative_wrench_variance_m',  # 29
    'force_along_motion',  # 30  share of |f| along the motion, signed: -1 resists it
    'force_across_motion',  # 31  share of |f| across the motion: pressing on a surface
    'force_out_of_path_plane',  # 32  share of |f| normal to the plane the path spans
)
#: The features of Table I (the paper's); the rest are this project's (docs/recognition.md).
N_TABLE_I = 30
N_FEATURES = len(FEATURE_NAMES)

# Powers below this are "zero" for the zero-power-crossing count (ID 21): 0.01 W is 1 N
# at 1 cm/s, well above what sensor noise on a still tool produces after resampling, so
# a press held still does not count noise flicker as energy-flow reversals.
ZERO_POWER_W = 0.01
#: Speed above which the tool counts as moving for features 30-31 [m/s]: a hand's
#: deliberate motion, above the differentiated noise of a wrist pose at 50 Hz.
MOVING_M_S = 0.005
#: A path spans a plane for feature 32 once its second extent (RMS) is PLANE_RATIO of its
#: first and PLANE_M [m]: a hand's wobble across a slide, not a pose's noise.
PLANE_RATIO = 0.1
PLANE_M = 0.003
# Peaks of |v| [m/s], |w| [rad/s], |f| [N], |m| [Nm] at or below these are sensor noise, no
# peak (time to max, IDs 7-10): a few times the noise of a strain-gauge wrist sensor and of
# velocities differentiated from 50 Hz poses.
PEAK_FLOORS = (0.005, 0.05, 1.0, 0.05)
# Lengths below these count as no motion at all (ratios and relative variances).
_EPS_LEN_M = 1e-6
# Angular speeds up to this [rad/s] are orientation noise and jitter, not rotation, for the
# angular path length (ID 2): the same floor as the time-to-max peak (PEAK_FLOORS[1]).
W_NOISE_RAD_S = PEAK_FLOORS[1]
# A rotation smaller than this [rad] (3 degrees) along the path has no shape to measure:
# the orientation ratios (IDs 4, 27) are 0 below it.
MIN_ROTATION_RAD = 0.05


def resample_grid(window: Samples, rate_hz: float = RESAMPLE_HZ) -> tuple[np.ndarray, ...]:
    """The window on the features' grid: (position (K,3), orientation (K,4), force (K,3),
    torque (K,3)) from the one resampler, `samples.resample_arrays` (ValueError for a
    window too short to measure)."""
    return resample_arrays(window, rate_hz)


def _angle_between(qa: np.ndarray, qb: np.ndarray) -> float:
    """Geodesic rotation angle [rad] between two unit quaternions.

    4 atan2(|a - b|, |a + b|) on the same hemisphere: exact to rounding also for tiny
    angles, where 2 arccos(a.b) loses half the digits.
    """
    a, b = qa.tolist(), qb.tolist()
    if sum(x * y for x, y in zip(a, b)) < 0:
        b = [-x for x in b]
    dm = math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))
    dp = math.sqrt(sum((x + y) ** 2 for x, y in zip(a, b)))
    return 4.0 * math.atan2(dm, dp)


_I3 = np.eye(3)


def _angular_velocity_cf(Q: np.ndarray, dt: float, out: np.ndarray | None = None) -> np.ndarray:
    """Base-frame angular velocity [rad/s] between consecutive quaternions, channels
    first: Q (4, K) x y z w -> (3, K-1), written into `out` if given.

    Table I's o-dot taken literally is the derivative of the quaternion's components,
    which is not a physical rate; the rotation vector of q_{k+1} q_k^-1 over dt is, and it
    rotates with the base frame, so its norm and its dot product with m are invariant.
    """
    V0, V1 = Q[0:3, :-1], Q[0:3, 1:]
    w0, w1 = Q[3, :-1], Q[3, 1:]
    # The vector part rotated by one and by two rows (y z x, z x y): the cross product
    # v1 x v0 as two 3-row products, so each step is one numpy call for all three axes.
    E = Q[_XYZXY]
    A, B = E[1:4], E[2:5]
    # Hamilton product q_{k+1} * conj(q_k), the rotation from one sample to the next:
    # scalar w1 w0 + v1.v0, vector w0 v1 - w1 v0 - v1 x v0.
    d = V1 * V0
    w = w1 * w0 + d[0] + d[1] + d[2]
    v = w0 * V1 - w1 * V0 - (A[:, 1:] * B[:, :-1] - B[:, 1:] * A[:, :-1])
    s = np.sqrt((v * v).sum(axis=0))
    # rotation vector = axis * angle, shortest rotation (w >= 0 hemisphere).
    scale = 2.0 * np.arctan2(s, np.abs(w)) / np.maximum(s, 1e-300)
    scale = np.where(s <= 1e-12, 2.0, scale)
    scale = np.where(w < 0, -scale, scale)
    return np.multiply(v, scale / dt, out=out)


_XYZXY = np.array([0, 1, 2, 0, 1])


def _angular_velocity(q: np.ndarray, dt: float) -> np.ndarray:
    """The same for q (K, 4): (K-1, 3)."""
    return _angular_velocity_cf(np.ascontiguousarray(q.T), dt).T


def _times_to_max(norms: np.ndarray, peak: list[float], span: int) -> list[float]:
    """Table I IDs 7-10, time to the maximum, as a fraction 0..1 of the window, of the rows
    |v|, |w|, |f|, |m| of `norms` (4, K), whose maxima are `peak`.

    Table I's argmax is a sample index (rate dependent) and, on a plateau such as a held
    press, lands on whichever sample the noise made largest. Here: the first time the
    norm reaches 90 % of its maximum (the end of the rise, stable under noise), as a
    fraction of the window so neither the rate nor the duration (feature 0) leaks in. A
    signal that never rises above its floor (sensor noise) has no peak: 0. Velocities live
    between grid points (offset 0.5: their row ends with a 0 that is no sample); `span` is
    the window in grid steps.
    """
    first = np.argmax(norms >= 0.9 * np.array(peak)[:, None], axis=1).tolist()
    return [
        (i + off) / span if pk > fl else 0.0
        for i, pk, fl, off in zip(first, peak, PEAK_FLOORS, (0.5, 0.5, 0.0, 0.0))
    ]


def _zero_power_crossings(power: np.ndarray) -> int:
    """Table I ID 21: sign changes of the power among samples with |P| > ZERO_POWER_W.

    Counting every sign change of f.v would count sensor noise on a still tool; with a
    dead band, only real reversals of the energy flow between robot and environment count.
    """
    s = np.sign(power[np.abs(power) > ZERO_POWER_W])
    return int(np.count_nonzero(s[1:] != s[:-1]))


def _r2_pair(c: np.ndarray, row_sums: np.ndarray) -> tuple[float, float]:
    """Table I IDs 22-23: coefficient of determination of f ~ A v + b and of m ~ B w + c,
    from c = [v; w; f; m] (12, n) on the same (midpoint) samples, whose row sums are
    `row_sums` (12,).

    A full 3x3 map (not one scalar per axis) keeps R^2 invariant to rotating the base
    frame. Normal equations on centred data (the intercept drops out), both fits from one
    Gram matrix and one (batched) solve; a tiny ridge keeps an axis without motion
    solvable. With fewer than 2 samples per parameter a fit is meaningless: 0.
    """
    n = c.shape[1]
    if n < 8:
        return 0.0, 0.0
    c = c - row_sums[:, None] / n  # rows v 0:3, w 3:6, f 6:9, m 9:12
    g = c @ c.T
    d = np.diagonal(g).tolist()
    tr_x = [d[0] + d[1] + d[2], d[3] + d[4] + d[5]]
    ss_tot = [d[6] + d[7] + d[8], d[9] + d[10] + d[11]]
    ridge = np.array([[[1e-9 * tr_x[0] + 1e-30]], [[1e-9 * tr_x[1] + 1e-30]]])  # (2, 1, 1)
    skip = [ss <= 1e-12 or tr <= 1e-18 for ss, tr in zip(ss_tot, tr_x)]
    gxx, gxy = g[_XX] + ridge * _I3, g[_XY]  # (2, 3, 3): the v-v, w-w / f-v, m-w blocks
    try:
        sol = np.linalg.solve(gxx, gxy)
    except np.linalg.LinAlgError:  # singular: solve only the fits that are not skipped
        sol = np.zeros_like(gxy)
        for i in range(2):
            if not skip[i]:
                sol[i] = np.linalg.solve(gxx[i], gxy[i])
    explained = (gxy * sol).reshape(2, 9).sum(axis=1).tolist()
    r2 = [0.0 if s else min(max(e / ss, 0.0), 1.0) for e, ss, s in zip(explained, ss_tot, skip)]
    return r2[0], r2[1]


# Index arrays of the two 3x3 blocks of the (12, 12) Gram matrix each fit needs:
# v-v and w-w (_XX), f-v and m-w (_XY), as g[_XX] -> (2, 3, 3).
_B3 = np.arange(3)
_XX = (np.array([0, 3])[:, None, None] + _B3[:, None], np.array([0, 3])[:, None, None] + _B3)
_XY = (np.array([0, 3])[:, None, None] + _B3[:, None], np.array([6, 9])[:, None, None] + _B3)


def extract(window: Samples) -> np.ndarray:
    """The features of one contact window (Table I's 30, then 30-32), in FEATURE_NAMES order.

    Raises ValueError for a window too short to measure (< 2 samples, zero duration) or
    with non-finite values. The grid is laid out channels first, one signal per row of one
    array, and linear and angular quantities side by side, because numpy reductions along
    the short axis of a (K, 3) array cost ten times more than along the long one, and
    rows that sit together are reduced in one call: a label's budget is spent on per-call
    overhead, not on arithmetic.
    """
    # Values near the float range overflow to inf on the way (a 1e300 N wrench squared):
    # no warnings, the finiteness check at the end refuses the window.
    with np.errstate(over='ignore', invalid='ignore'):
        return _extract(window)


def _extract(window: Samples) -> np.ndarray:
    p, q, f, m = resample_grid(window)
    k = len(p)
    dt = 1.0 / RESAMPLE_HZ
    # Every signal is one row of B (37, K), each row contiguous (np.vstack of the
    # transposes would lay the grid out column-major, and every row operation would be
    # strided), grouped so that one numpy call reduces many rows at once: a label's budget
    # goes on per-call overhead, not on arithmetic. Rows 0:16 live between grid points
    # (K-1 values; the last column is no sample): v 0:3, w 3:6, f 6:9, m 9:12 at the
    # midpoints, power f.v, m.w 12:14, |v|, |w| 14:16. Rows 16:37 are on the grid (K):
    # |f|, |m| 16:18, p 18:21, f 21:24, m 24:27, the squares of f and m 27:33, q 33:37.
    B = np.empty((37, k))
    B[18:21], B[21:24], B[24:27], B[33:37] = p.T, f.T, m.T, q.T
    P, FM, Q = B[18:21], B[21:27], B[33:37]
    C = B[0:12, :-1]  # [v; w; f; m] at the midpoints
    VW, FM_mid = C[0:6], C[6:12]
    z = np.empty(N_FEATURES)

    # 0 Duration. Table I: N samples is rate dependent; seconds are not.
    z[0] = float(window.t[-1] - window.t[0])

    # Velocities live between grid points; forces are averaged onto the same midpoints,
    # so power f.v and work sum(f.v dt) = sum(f.dp) are consistent line integrals.
    np.subtract(P[:, 1:], P[:, :-1], out=VW[0:3])
    VW[0:3] /= dt
    _angular_velocity_cf(Q, dt, out=VW[3:6])
    np.add(FM[:, 1:], FM[:, :-1], out=FM_mid)
    FM_mid *= 0.5
    np.sum((FM_mid * VW).reshape(2, 3, -1), axis=1, out=B[12:14, :-1])  # f.v, m.w
    # Norms |v|, |w|, |f|, |m| side by side (rows 14:18), |v| and |w| ending in a 0.
    np.sum((VW * VW).reshape(2, 3, -1), axis=1, out=B[14:16, :-1])
    B[14:16, -1] = 0.0
    np.multiply(FM, FM, out=B[27:33])
    np.sum(B[27:33].reshape(2, 3, k), axis=1, out=B[16:18])
    norms = np.sqrt(B[14:18], out=B[14:18])
    # Every row's sum in two calls: the midpoint rows without their last column.
    mid_sum = B[0:16, :-1].sum(axis=1)
    grid_sum = B[16:37].sum(axis=1)
    s_v, s_w = mid_sum[14:16].tolist()
    s_f, s_m = grid_sum[0:2].tolist()

    # 1-2 Path length: sum |x-dot| dt (Table I omits dt); for o the total rotation angle,
    # counting only angular speed above the noise floor. Summed raw, the orientation noise
    # of a tool that does not turn (0.015-0.03 rad/s in every non-turning skill of the
    # simulated data) adds up with the contact's duration: d_o grew from 0.015 rad (touch,
    # 0.9 s) to 0.12 rad (insert, 6 s) without any rotation, and so did the ratios 4 and
    # 27 divided by it, making them a duration times sensor-noise measure instead of a
    # rotation one. A dead band, as for the zero-power crossings: a deliberate rotation
    # (faster than 3 deg/s) keeps its exact length.
    d_p = s_v * dt
    w_n = norms[1, :-1]
    d_o = float(w_n[w_n > W_NOISE_RAD_S].sum()) * dt
    z[1], z[2] = d_p, d_o
    # 5-6 Distance. Table I: ||o_N - o_1|| of quaternion components is no distance;
    # the geodesic angle between first and last orientation is.
    z[5] = math.dist(P[:, 0].tolist(), P[:, -1].tolist())
    z[6] = _angle_between(Q[:, 0], Q[:, -1])
    # 3-4 Path length ratio (straightness, 0..1); 0 when there was no motion.
    z[3] = min(z[5] / d_p, 1.0) if d_p > _EPS_LEN_M else 0.0
    z[4] = min(z[6] / d_o, 1.0) if d_o > MIN_ROTATION_RAD else 0.0

    # 7-10 Time to maximum of |v|, |w|, |f|, |m| (fraction of the window).
    peak = norms.max(axis=1).tolist()  # the 0 after |v|, |w| changes no maximum
    z[7:11] = _times_to_max(norms, peak, k - 1)

    # 11-14 Mean absolute value: time average of the norm.
    z[11], z[12] = s_v / (k - 1), s_w / (k - 1)
    z[13], z[14] = s_f / k, s_m / k
    # 15-16 Normalised sum: norm of the time-averaged vector (1/N ||sum x_t||).
    fm_mean = (grid_sum[5:11] / k).tolist()
    f_mean, m_mean = fm_mean[:3], fm_mean[3:]
    z[15] = math.hypot(*f_mean)
    z[16] = math.hypot(*m_mean)

    # 17-20 Work and mean power. Table I sums f.p-dot without dt (rate dependent); work
    # is the integral: W = sum f.v dt [J]; mean power = W / duration [W]. Signed: the
    # wrench is what the environment applies to the robot, so friction gives W < 0.
    work_p, work_o = (mid_sum[12:14] * dt).tolist()
    z[17], z[18] = work_p, work_o
    z[19] = work_p / ((k - 1) * dt)
    z[20] = work_o / ((k - 1) * dt)
    # 21 Zero-power crossings.
    z[21] = _zero_power_crossings(B[12, :-1])
    # 22-23 Linear regression R^2 of f on v and m on w.
    z[22], z[23] = _r2_pair(C, mid_sum[0:12])

    # 24-25 Position linearity / planarity: explained-variance ratio of the first one / two
    # principal components. Table I prints (tr V - V11)/tr V, which is 1 - linearity, and
    # (tr V - V11 + V22)/tr V, which is no variance ratio; the PCA definitions in the text
    # are used. No motion at all: isotropic (1/3, 2/3).
    pc = P - grid_sum[2:5, None] / k
    cov = pc @ pc.T / k
    lam = np.linalg.eigvalsh(cov).tolist()  # ascending
    tr = lam[0] + lam[1] + lam[2]
    if tr > _EPS_LEN_M**2:
        z[24] = lam[2] / tr
        z[25] = (lam[2] + lam[1]) / tr
    else:
        z[24], z[25] = 1.0 / 3.0, 2.0 / 3.0

    # 26-27 Relative spatial variance. Table I: ||var(x)|| / d_x uses per-axis variances
    # (not rotation invariant) of squared units; here the RMS spread sqrt(trace cov) over
    # the path length, dimensionless. For o the spread is the RMS geodesic angle from the
    # mean orientation (quaternion components have no variance in a physical sense).
    z[26] = math.sqrt(max(tr, 0.0)) / d_p if d_p > _EPS_LEN_M else 0.0
    if d_o > MIN_ROTATION_RAD:
        q_mean = grid_sum[17:21]
        # 2 arccos |q.q_mean|: precise to ~1e-8 rad, plenty for a spread.
        d = np.abs((q_mean / math.sqrt(q_mean @ q_mean)) @ Q)
        ang = 2.0 * np.arccos(np.minimum(d, 1.0))
        z[27] = math.sqrt((ang @ ang) / k) / d_o
    else:
        z[27] = 0.0

    # 28-29 Relative wrench variance: RMS spread of f (m) over its peak norm, for the same
    # reasons dimensionless and rotation invariant.
    sq = grid_sum[11:17].tolist()
    f_max, m_max = peak[2], peak[3]
    f_var = (sq[0] + sq[1] + sq[2]) / k - (f_mean[0] ** 2 + f_mean[1] ** 2 + f_mean[2] ** 2)
    m_var = (sq[3] + sq[4] + sq[5]) / k - (m_mean[0] ** 2 + m_mean[1] ** 2 + m_mean[2] ** 2)
    z[28] = math.sqrt(max(f_var, 0.0)) / f_max if f_max > 0 else 0.0
    z[29] = math.sqrt(max(m_var, 0.0)) / m_max if m_max > 0 else 0.0

    # 30-31 (not Table I) How the contact force sits to the motion while the tool moves:
    # the force-weighted mean of cos and sin of the angle between f and v, i.e. the
    # shares of |f| along (signed) and across the motion. Friction and an object pushed
    # resist the motion (-1); a surface pressed while sliding pushes across it (+1 across);
    # a person pulling the tool drives it (+1). The work (17) says how much, these say
    # which way, independent of the teacher's force and speed. No motion: 0, 0.
    v_n = norms[0, :-1]
    moving = v_n > MOVING_M_S
    z[30] = z[31] = 0.0
    if np.count_nonzero(moving) >= 2:
        f_n = np.sqrt(np.sum(FM_mid[0:3, moving] ** 2, axis=0))
        along = B[12, :-1][moving] / v_n[moving]
        total = float(f_n.sum())
        if total > 0.0:
            z[30] = float(along.sum()) / total
            z[31] = float(np.sqrt(np.maximum(f_n * f_n - along * along, 0.0)).sum()) / total
    # 32 (not Table I) How much of the force is normal to the plane the path spans (the
    # normal: the positions' least principal axis), force-weighted |cos|. Pressed and
    # slid, the surface holds the path in its plane and pushes out of it (1); followed
    # around a contour, the edge pushes within the path's plane, towards its inside (0).
    # It tells the two by what the paper defines them as, whatever the surface's
    # orientation. A path without a plane (a line, a point: its second extent small
    # beside its first, or beside PLANE_M, or no larger than its third) has a normal that
    # is the noise's, different at every rate: there the value is pulled to 0.5, "either",
    # in proportion to how little plane there is.
    z[32] = 0.5
    if s_f > 0.0 and lam[1] > 0.0:
        normal = np.linalg.eigh(cov)[1][:, 0]
        share = float(np.abs(normal @ FM[0:3]).sum()) / s_f
        e0, e1, e2 = (math.sqrt(max(v, 0.0)) for v in lam)
        plane = min(1.0, e1 / (PLANE_RATIO * e2), e1 / PLANE_M) * (1.0 - e0 / e1)
        z[32] = 0.5 + plane * (share - 0.5)
    if not np.isfinite(z).all():  # a NaN or inf anywhere in the window reaches some feature
        raise ValueError('a contact window with NaN or infinite values cannot be measured')
    return z


def extract_many(windows: list[Samples]) -> np.ndarray:
    """Feature matrix (n, 33) of several windows."""
    return np.array([extract(w) for w in windows], dtype=np.float64).reshape(-1, N_FEATURES)


class FeatureExtractor:
    """Table I features as a scikit-learn transformer: windows in, (n, 33) matrix out.

    Stateless, so `fit` learns nothing; it lets a Pipeline start from raw windows
    (cross-validation and grid search over windows). A 2-D float array passes through
    unchanged, so the same Pipeline also works on precomputed features.
    """

    def fit(self, X, y=None) -> FeatureExtractor:
        return self

    def transform(self, X) -> np.ndarray:
        if isinstance(X, np.ndarray) and X.ndim == 2 and X.dtype.kind == 'f':
            return X
        return extract_many(list(X))

    def fit_transform(self, X, y=None) -> np.ndarray:
        return self.transform(X)

    def get_params(self, deep: bool = True) -> dict:
        return {}

    def set_params(self, **params) -> FeatureExtractor:
        return self
