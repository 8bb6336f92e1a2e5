"""Reading a skill instance from a contact window (docs/skills.md: per skill what it needs,
how each parameter is read and what makes it unknown).

The window is first resampled onto a 50 Hz grid (the one resampler, core.samples), so a
1 kHz window and a 50 Hz one read alike and the sensor noise is averaged. The contact is
where the force or the moment is above the noise (signals.F_CONTACT, M_CONTACT); its first
sample is the first contact, the task frame's origin. The wrench is what the environment
applies to the robot, so a press on a table reads +z and its contact normal points up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import matrix_to_quat, quat_conj, quat_mul, rotvec_between
from ..samples import GRASP_UNKNOWN, Samples, resample_arrays
from ..skills import skill_id
from . import signals as sg
from .instance import NEEDS, SkillInstance

#: Shorter contacts are not read at all [s]: five grid samples.
MIN_CONTACT_S = 0.1
#: Rotations below this [rad] (3 degrees) are orientation noise and tremor, no turn.
MIN_ROTATION_RAD = 0.05
#: Motions shorter than this [m] give no direction (slide, contour, push) ...
MIN_MOTION_M = 0.005
#: ... and an approach shorter than this [m] none (touch).
MIN_APPROACH_M = 0.0005
#: How far before the first contact the approach is read from, when the window has it [s].
APPROACH_S = 0.2
#: time_limit_s = TIME_FACTOR x the contact's duration + SEARCH_S: an execution at a third
#: of the taught pace, plus a guarded search for an object moved by up to 5 cm at 1 cm/s.
TIME_FACTOR = 3.0
SEARCH_S = 5.0
#: Most points kept in `path`.
MAX_PATH_POINTS = 200
#: A gripper opens when its width falls by more than this (0 open .. 1 closed).
OPENING = 0.05
#: A force direction is steady when the mean force is at least this fraction of the mean
#: force magnitude (a quarter turn round a corner keeps 0.9; forces that cancel do not).
STEADY = 0.5
#: Insert: the insertion force is read where the peg is at least this deep (of the depth).
BOTTOM = 0.8
# Sliding, the friction is taken out of the normal until it no longer turns it (each pass
# removes the friction along the motion in the plane the last normal gives; two passes
# left a slide on friction 0.8 leaning 23 degrees), at most this many passes.
NORMAL_ITERATIONS = 30


@dataclass
class _Contact:
    """The window on the grid from its first to its last contact sample."""

    dt: float
    t: np.ndarray  # (K,) s since the first contact
    p: np.ndarray
    q: np.ndarray
    f: np.ndarray
    m: np.ndarray
    v: np.ndarray  # velocity (K, 3)
    w: np.ndarray  # angular speed (K,)
    width: np.ndarray
    grasp: np.ndarray
    before: np.ndarray  # the position APPROACH_S before the first contact (or the window's first)

    @property
    def pressing(self) -> np.ndarray:
        return np.linalg.norm(self.f, axis=1) > sg.F_CONTACT


class _Reading:
    """The parameters read so far and why the missing ones are missing."""

    def __init__(self, skill: str):
        self.skill = skill
        self.values: dict = {}
        self.unknown: dict[str, str] = {}

    def put(self, name: str, value, why: str = '') -> None:
        known = bool(np.any(value != 0.0)) if isinstance(value, np.ndarray) else np.isfinite(value)
        if known:
            self.values[name] = value
        elif name in NEEDS[self.skill]:
            self.unknown[name] = why


def extract(
    window: Samples,
    skill: str,
    window_id: int = 0,
    *,
    corrected: bool = False,
    model_version: int = 0,
    epoch_ns: int = 0,
    frame_id: str = '',
) -> SkillInstance:
    """The instance of `skill` that `window` shows (times in s since `epoch_ns`).

    What the window does not give is NaN (zeros) and, where the skill needs it, named in
    `unknown`. Raises UnknownSkillError (a ValueError) for an unknown skill and ValueError
    for a window with NaN or infinite values."""
    skill = skill_id(skill)
    n = len(window)
    head = {
        'window_id': window_id,
        'skill': skill,
        'corrected': corrected,
        'model_version': model_version,
        'frame_id': frame_id,
        'start_ns': epoch_ns + int(round(float(window.t[0]) * 1e9)) if n else epoch_ns,
        'end_ns': epoch_ns + int(round(float(window.t[-1]) * 1e9)) if n else epoch_ns,
        'grasp_start': int(window.grasp_status[0]) if n else GRASP_UNKNOWN,
        'grasp_end': int(window.grasp_status[-1]) if n else GRASP_UNKNOWN,
    }
    if n and not window.all_finite():
        raise ValueError('the window holds NaN or infinite values')
    try:
        p, q, f, m, width, grasp = resample_arrays(window, sg.RATE_HZ, with_gripper=True)
    except ValueError as e:
        return _nothing(head, skill, f'the window is too short to read ({e})')
    contact = (np.linalg.norm(f, axis=1) > sg.F_CONTACT) | (
        np.linalg.norm(m, axis=1) > sg.M_CONTACT
    )
    idx = np.flatnonzero(contact)
    dt = 1.0 / sg.RATE_HZ
    if len(idx) < 3 or (idx[-1] - idx[0]) * dt < MIN_CONTACT_S:
        span = (idx[-1] - idx[0]) * dt if len(idx) else 0.0
        return _nothing(
            head,
            skill,
            f'too short: {span:.2f} s of contact (force above {sg.F_CONTACT:g} N or moment '
            f'above {sg.M_CONTACT:g} Nm), at least {MIN_CONTACT_S:g} s',
        )
    i0, i1 = int(idx[0]), int(idx[-1]) + 1
    v = sg.velocity(p, dt)
    w = np.zeros(len(q))
    if len(q) > 1:
        d = quat_mul(q[1:], quat_conj(q[:-1]))  # sample to sample
        w[1:] = sg.smooth(2.0 * np.arctan2(np.linalg.norm(d[:, :3], axis=1), np.abs(d[:, 3])) / dt)
    c = _Contact(
        dt,
        np.arange(i1 - i0) * dt,
        p[i0:i1],
        q[i0:i1],
        f[i0:i1],
        m[i0:i1],
        v[i0:i1],
        w[i0:i1],
        width[i0:i1],
        grasp[i0:i1],
        p[max(0, i0 - int(round(APPROACH_S / dt)))],
    )
    r = _Reading(skill)
    duration = (i1 - 1 - i0) * dt
    r.put('duration_s', duration)
    r.put('time_limit_s', TIME_FACTOR * duration + SEARCH_S)
    _READERS[skill](c, r)
    return _assemble(head, c, r)


def _nothing(head: dict, skill: str, why: str) -> SkillInstance:
    return SkillInstance(**head, unknown={k: why for k in NEEDS[skill]})


def _assemble(head: dict, c: _Contact, r: _Reading) -> SkillInstance:
    vals = r.values
    z = vals.get('contact_normal')
    if z is None:
        z = vals.get('rotation_axis', vals.get('motion_direction', np.zeros(3)))
    R = sg.frame(z, vals.get('motion_direction', np.zeros(3)))
    extra = {}
    if 'path' in vals:
        keep = sg.thin(len(c.p), MAX_PATH_POINTS)
        extra['path'] = (c.p[keep] - c.p[0]) @ R
        extra['path_t'] = c.t[keep]
    scalars = {k: v for k, v in vals.items() if k not in ('path',)}
    return SkillInstance(
        **head,
        task_position=c.p[0],
        task_orientation=matrix_to_quat(R),
        **scalars,
        **extra,
        unknown=r.unknown,
    )


# ----------------------------------------------------------------------- directions


def _normal(c: _Contact, sliding: bool = False) -> tuple[np.ndarray, str]:
    """The contact normal: the direction of the mean contact force over the samples above
    the noise (a mean of vectors weights each direction by its force). Sliding, the
    friction along the motion is taken out first (it is along the velocity, the normal
    force across it), twice, as the plane the motion lies in comes from the normal."""
    on = c.pressing
    if on.sum() < 3:
        return np.zeros(3), f'no contact force above {sg.F_CONTACT:g} N'
    f = c.f[on]
    n = sg.unit(f.sum(axis=0))
    if sliding:
        v = c.v[on]
        for _ in range(NORMAL_ITERATIONS):
            vp = v - np.outer(v @ n, n)
            moving = np.linalg.norm(vp, axis=1) > sg.V_MOVE
            d = vp / np.maximum(np.linalg.norm(vp, axis=1), 1e-12)[:, None]
            fn = f - np.where(moving[:, None], np.einsum('ij,ij->i', f, d)[:, None] * d, 0.0)
            n_new = sg.unit(fn.sum(axis=0))
            turned = float(np.linalg.norm(n_new - n))
            n = n_new
            if turned < 1e-5:
                break
        f = fn
    steadiness = float(np.linalg.norm(f.mean(axis=0)) / np.linalg.norm(f, axis=1).mean())
    if steadiness < STEADY:
        return np.zeros(3), (
            f'the contact force has no steady direction (its mean is {steadiness:.2f} of its '
            'magnitude: the normal turns, or forces cancel)'
        )
    return n, ''


def _in_plane(c: _Contact, n: np.ndarray) -> np.ndarray:
    return c.p - np.outer(c.p @ n, n) if n.any() else c.p


def _direction(points: np.ndarray) -> tuple[np.ndarray, float, str]:
    d, extent = sg.principal(points)
    if extent < MIN_MOTION_M:
        return np.zeros(3), extent, f'it moved only {extent * 1e3:.1f} mm'
    return d, extent, ''


def _moving(c: _Contact, n: np.ndarray) -> np.ndarray:
    """Samples in contact where the tool slides (speed across n above V_MOVE)."""
    v = c.v - np.outer(c.v @ n, n) if n.any() else c.v
    return c.pressing & (np.linalg.norm(v, axis=1) > sg.V_MOVE)


# -------------------------------------------------------------------------- skills


def _touch(c: _Contact, r: _Reading) -> None:
    n, why = _normal(c)
    r.put('contact_normal', n, why)
    if not n.any():
        r.put('threshold', float('nan'), why)
        r.put('motion_direction', np.zeros(3), why)
        return
    s = c.f @ n
    k = int(np.argmax(s))
    r.put('threshold', float(s[k]))
    d = c.p[k] - c.before
    if np.linalg.norm(d) < MIN_APPROACH_M:
        r.put('motion_direction', np.zeros(3), 'no approach motion in the window')
    else:
        r.put('motion_direction', sg.unit(d))


def _press(c: _Contact, r: _Reading) -> None:
    n, why = _normal(c)
    r.put('contact_normal', n, why)
    if not n.any():
        r.put('force', float('nan'), why)
        r.put('hold_s', float('nan'), why)
        return
    level, hold, _, _ = sg.plateau(c.f @ n, c.dt)
    why = f'the force never settled within {sg.PLATEAU_TOL:.0%} for {sg.MIN_HOLD_S:g} s'
    r.put('force', level, why)
    r.put('hold_s', hold, why)


def _sliding(c: _Contact, r: _Reading, contour: bool) -> None:
    n, why = _normal(c, sliding=True)
    r.put('contact_normal', n, why)
    d, _, dwhy = _direction(_in_plane(c, n))
    r.put('motion_direction', d, dwhy)
    moving = _moving(c, n)
    if moving.sum() < 3:
        r.put('force', float('nan'), 'the tool never slid while in contact')
    elif contour:
        # The normal turns along a contour: the force across the motion, wherever it points.
        v = c.v[moving] / np.linalg.norm(c.v[moving], axis=1)[:, None]
        f = c.f[moving]
        across = f - np.einsum('ij,ij->i', f, v)[:, None] * v
        r.put('force', float(np.median(np.linalg.norm(across, axis=1))))
    elif n.any():
        r.put('force', float(np.median(c.f[moving] @ n)))
    if not contour:
        vp = c.v - np.outer(c.v @ n, n) if n.any() else c.v
        speed = np.linalg.norm(vp, axis=1)
        length = float(speed[moving].sum() * c.dt)
        r.put('distance', length if moving.sum() >= 3 else float('nan'), 'the tool never slid')
    if d.any():
        r.values['path'] = True  # _assemble lays the path out
    else:
        r.unknown['path'] = dwhy


def _press_and_slide(c: _Contact, r: _Reading) -> None:
    _sliding(c, r, contour=False)


def _contour(c: _Contact, r: _Reading) -> None:
    _sliding(c, r, contour=True)


def _insert(c: _Contact, r: _Reading) -> None:
    n, why = _normal(c)
    r.put('contact_normal', n, why)
    # The insertion axis: the motion against the contact force (into the hole, whose
    # rim and bottom push back along the mean contact force), not the slide along the
    # rim while feeling for the hole (across it). Along the walls the instantaneous force
    # is their lateral push and friction, so the mean force is the reference.
    if not n.any():
        for k in ('motion_direction', 'distance', 'force'):
            r.put(k, np.zeros(3) if k == 'motion_direction' else float('nan'), why)
        return
    dp = np.diff(sg.smooth(c.p), axis=0)
    step = np.linalg.norm(dp, axis=1)
    against = (dp @ -n > np.cos(np.pi / 4) * step) & (step > sg.V_MOVE * c.dt) & c.pressing[1:]
    total = dp[against].sum(axis=0)
    if np.linalg.norm(total) < 2 * MIN_APPROACH_M:
        why = 'no motion against the contact force'
        for k in ('motion_direction', 'distance', 'force'):
            r.put(k, np.zeros(3) if k == 'motion_direction' else float('nan'), why)
        return
    a = sg.unit(total)
    r.put('motion_direction', a)
    depth_at = sg.smooth(c.p - c.p[0]) @ a
    depth = float(depth_at.max())
    r.put('distance', depth)
    bottom = depth_at >= BOTTOM * depth
    level, _, _, _ = sg.plateau(np.where(bottom, c.f @ -a, 0.0), c.dt)
    r.put('force', level, 'the force at the bottom never settled')


def _hand_over(c: _Contact, r: _Reading) -> None:
    on = c.pressing
    if on.sum() < 3:
        why = f'no pull above {sg.F_CONTACT:g} N'
        r.put('motion_direction', np.zeros(3), why)
        r.put('threshold', float('nan'), why)
        return
    d = sg.unit(c.f[on].sum(axis=0))  # the force the person exerts on the robot
    r.put('motion_direction', d)
    pull = sg.running_median(c.f @ d)
    if (c.grasp == GRASP_UNKNOWN).any() or not np.isfinite(c.width).all():
        r.put('threshold', float('nan'), 'no gripper data (grasp status UNKNOWN)')
        return
    opened = (c.width < c.width[0] - OPENING) | ((c.grasp[0] == 1) & (c.grasp == -1))
    if opened.any():
        r.put('threshold', float(pull[int(np.argmax(opened))]))
        return
    # Never let go in the window: a release needs at least the pull the person held.
    level, _, _, _ = sg.plateau(pull, c.dt)
    r.put('threshold', level, 'the gripper never opened and the pull never settled')


def _turn(c: _Contact, r: _Reading) -> None:
    """The turn from the orientation (a handle, knob or key turned in the hand, a lever
    the hand turns with), else from the path (a crank's handle spins in the grip: the
    hand keeps its orientation and goes round the crank's axis). The torque is the
    environment's moment about the axis, negated (the robot's, against the friction):
    about the centre of the arc the hand went round, where it went round one (a lever, a
    crank: lever arm x force), else about the tool's own axis (the wrist moment)."""
    rv = rotvec_between(c.q[0], c.q[-1])
    angle = float(np.linalg.norm(rv))
    # Only where the hand moves: a hold would crowd the fit onto one point of any path.
    arc = sg.circle(c.p[np.linalg.norm(c.v, axis=1) > sg.V_MOVE])
    if angle >= MIN_ROTATION_RAD:
        axis = rv / angle
        turning = c.w > sg.W_TURN
    elif arc is not None:
        axis, angle, _ = arc
        turning = np.linalg.norm(c.v, axis=1) > sg.V_MOVE
    else:
        why = f'rotation {angle:.3f} rad, below the {MIN_ROTATION_RAD:g} rad of noise'
        for k in ('rotation_axis', 'angle', 'torque'):
            r.put(k, np.zeros(3) if k == 'rotation_axis' else float('nan'), why)
        return
    moment = c.m @ axis
    if arc is not None and abs(float(arc[0] @ axis)) > np.cos(np.pi / 6):
        moment = moment + np.cross(c.p - arc[2], c.f) @ axis
    torque = -float(np.median(moment[turning])) if turning.sum() >= 3 else float('nan')
    r.put('rotation_axis', axis)
    r.put('angle', angle)
    r.put('torque', torque, 'it never turned faster than noise')
    # Pressed on a dial or into a drive: the push along the axis, where there is one.
    on = c.pressing
    if on.sum() >= 3 and np.linalg.norm(c.f[on].mean(axis=0)) > 2 * sg.F_CONTACT:
        n, _ = _normal(c)
        if n.any():
            r.put('contact_normal', n)
            r.put('force', float(np.median(c.f[on] @ n)))


def _push(c: _Contact, r: _Reading) -> None:
    n, why = _normal(c)
    r.put('contact_normal', n, why)
    d, _, dwhy = _direction(c.p)
    r.put('motion_direction', d, dwhy)
    if not d.any():
        r.put('distance', float('nan'), dwhy)
        r.unknown['path'] = dwhy
    else:
        r.put('distance', float((c.p[-1] - c.p[0]) @ d))
        r.values['path'] = True
    moving = c.pressing & (np.linalg.norm(c.v, axis=1) > sg.V_MOVE)
    if moving.sum() >= 3 and n.any():
        r.put('force', float(np.median(c.f[moving] @ n)))
    else:
        r.put('force', float('nan'), why or 'it never moved while in contact')


_READERS = {
    'touch': _touch,
    'press': _press,
    'press_and_slide': _press_and_slide,
    'contour': _contour,
    'insert': _insert,
    'hand_over': _hand_over,
    'turn': _turn,
    'push': _push,
}
