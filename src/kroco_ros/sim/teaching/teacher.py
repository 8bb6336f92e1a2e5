"""The scripted teacher: one randomised demonstration plan per skill (paper Sec. III-A).

Every plan is approach in free motion, the contact interaction, retreat. The teacher's
hand guides the compliant robot through impedance targets; along a surface normal it
limits the pushing force (force control), the way a person presses with a chosen force.
All positions are in the world (table) frame; `scene.env` says where things are.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from ..robot import FINGER_MAX_OPENING, FINGER_SPEED, Target, quat_mul, quat_to_matrix
from .motion import (
    APPROACH,
    CONTACT,
    RETREAT,
    Key,
    Phase,
    Plan,
    axis_angle,
    hand_down,
    hold,
    minjerk,
    move,
)
from .spindles import KeyDrive

UP = np.array([0.0, 0.0, 1.0])
DOWN = -UP
INSIDE = 0.02  # how far beyond a surface the teacher aims when pressing [m]


def _u(rng, lo, hi) -> float:
    return float(rng.uniform(lo, hi))


def _hand_yaw(scene, rng, spread=0.4) -> float:
    # Near the yaw of the robot's rest posture, so the wrist stays comfortable.
    return scene.base_yaw + _u(rng, -spread, spread)


def _start_key(rng, above: np.ndarray, orn, opening=None) -> Key:
    # The teacher comes from any side, steeply or from up to 12 cm away.
    az, r = _u(rng, 0, 2 * np.pi), _u(rng, 0.0, 0.12)
    off = np.array([r * np.cos(az), r * np.sin(az), _u(rng, 0.08, 0.16)])
    return Key(above + off, orn, opening=opening)


def _table_axis(rng) -> np.ndarray:
    """A direction along one of the table's axes (slides stay on them: docs/simulation.md)."""
    k = int(rng.integers(4))
    return np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]][k], dtype=float)


def _press_on_surface(
    scene, rng, force, ramp, hold_s, approach_speed, slide=None, tilt_max=0.35, inside=INSIDE
) -> Plan:
    """Touch, press or press-and-slide on a horizontal surface (paper Sec. III-A).

    slide: None or a list of displacement vectors (along the table's axes) to slide
    through while pressing with `force`.
    """
    env = scene.env
    top = float(env.params.get('top', 0.0))
    # A compliant pad gives under the tool: aim deeper by what it yields.
    give = 1.0 / env.params['stiffness'] if 'stiffness' in env.params else 0.0
    jitter = np.array([_u(rng, -0.03, 0.03), _u(rng, -0.03, 0.03), 0.0])
    if slide:
        # Start the slide so that its middle lies over the surface's centre.
        jitter = jitter * 0.3 - 0.5 * np.sum(slide, axis=0)
    point = env.centre + jitter + [0, 0, top]
    orn = hand_down(_hand_yaw(scene, rng), _u(rng, 0, 2 * np.pi), _u(rng, 0, tilt_max))
    pre_h = _u(rng, 0.015, 0.03)
    start = _start_key(rng, point, orn)
    first = min(force, _u(rng, 2.8, 4.0))  # the force the first contact settles at
    phases, touchdown, reach = _guarded_descent(
        scene, point, orn, start, pre_h, first, _u(rng, 1.0, 1.8), approach_speed, give
    )
    # Force control along the normal: the spring pushes with at most k e_n, so aim deep
    # enough for the full force (with the tool's own 1.3 x for styles that press harder).
    inside = inside + 1.3 * force * give
    k = touchdown.but(position=point + max(inside, reach) * DOWN, push_force=force)
    phases.append(move(CONTACT, touchdown, k, ramp))
    phases.append(hold(CONTACT, k, hold_s))
    for d in slide or ():
        k2 = k.but(position=k.position + d)
        phases.append(move(CONTACT, k, k2, float(np.linalg.norm(d)) / _u(rng, 0.03, 0.07)))
        k = k2
        phases.append(hold(CONTACT, k, _u(rng, 0.05, 0.3)))
    lift = k.but(position=point + pre_h * UP, push_force=0.0)
    phases.append(move(RETREAT, k, lift, _u(rng, 0.3, 0.6)))
    end = Key(
        lift.position + np.array([_u(rng, -0.06, 0.06), _u(rng, -0.06, 0.06), _u(rng, 0.06, 0.12)]),
        orn,
    )
    phases.append(move(RETREAT, lift.but(push_dir=None), end, _u(rng, 0.8, 1.4)))
    return Plan(phases, info={'contact_point': point, 'force': force})


def _guarded_descent(scene, point, orn, start: Key, pre_h, first, approach_s, speed, give=0.0):
    """Free motion from `start` to `pre_h` above `point`, then down at `speed` until just
    past the surface, where the spring pushes with `first` (plus what a compliant
    surface gives). The two phases, the key at touchdown and how far past it aims."""
    pre = Key(point + pre_h * UP, orn)
    reach = 1.5 * first / scene.robot.gains.k_lin + 0.002 + first * give
    touchdown = Key(point + reach * DOWN, orn, push_dir=DOWN, push_force=first)
    phases = [
        move(APPROACH, start, pre, approach_s),
        move(
            APPROACH,
            pre.but(push_dir=DOWN, push_force=first),
            touchdown,
            (pre_h + reach) / speed,
            linear=True,
        ),
    ]
    return phases, touchdown, reach


def _tilt_max(scene) -> float:
    # Different tool frames (paper Sec. V-A): a held tool may lean up to 30 deg; the bare
    # gripper 20 deg (further, the hand's edge meets the surface before the fingertips).
    return 0.35 if scene.tool.shape == 'none' else 0.52


def _drawn_press(scene, rng, force, ramp, hold_s, approach_speed, **kw) -> Plan:
    """`_press_on_surface` with force, ramp, hold and approach speed drawn, in this order,
    from the [lo, hi] ranges given."""
    return _press_on_surface(
        scene,
        rng,
        force=_u(rng, *force),
        ramp=_u(rng, *ramp),
        hold_s=_u(rng, *hold_s),
        approach_speed=_u(rng, *approach_speed),
        **kw,
    )


def plan_touch(scene, rng) -> Plan:
    # A slight contact: the force stays low and is released almost at once.
    return _drawn_press(
        scene,
        rng,
        (3.0, 5.0),
        (0.05, 0.15),
        (0.05, 0.35),
        (0.01, 0.02),
        inside=0.006,
        tilt_max=_tilt_max(scene),
    )


def plan_press(scene, rng) -> Plan:
    # A desired force level, built up, held and released.
    return _drawn_press(
        scene, rng, (8.0, 25.0), (0.3, 0.8), (0.8, 2.5), (0.01, 0.025), tilt_max=_tilt_max(scene)
    )


PATH_SHAPES = ('stroke', 'back_and_forth', 'corner', 'zigzag')


def _slide_path(rng, shape: str) -> list[np.ndarray]:
    """The legs of a slide (displacements along the table's axes, docs/simulation.md)."""
    u = _table_axis(rng)
    v = np.cross(UP, u) * (1 if rng.random() < 0.5 else -1)
    length = _u(rng, 0.08, 0.18)
    if shape == 'stroke':
        return [u * length]
    if shape == 'back_and_forth':
        return [u * length, -u * length * _u(rng, 0.6, 1.0)]
    if shape == 'corner':  # along one axis, then round a corner along the other
        return [u * _u(rng, 0.06, 0.12), v * _u(rng, 0.06, 0.12)]
    # zigzag: strokes along u, stepping sideways in between (wiping a strip)
    legs, step = [], _u(rng, 0.02, 0.035)
    for k in range(int(rng.integers(3, 5))):
        legs.append(u * _u(rng, 0.06, 0.1) * (1 if k % 2 == 0 else -1))
        legs.append(v * step)
    return legs[:-1]


def plan_press_and_slide(scene, rng) -> Plan:
    # A normal force kept while sliding along the surface (polishing, wiping).
    shape = PATH_SHAPES[int(rng.integers(len(PATH_SHAPES)))]
    strokes = _slide_path(rng, shape)
    plan = _drawn_press(
        scene, rng, (5.0, 15.0), (0.2, 0.5), (0.1, 0.4), (0.01, 0.025), slide=strokes, tilt_max=0.15
    )
    plan.info['path_shape'] = shape
    return plan


# --------------------------------------------------------------------------- contour
def _path_phase(
    points: np.ndarray, normals: np.ndarray, orn, force: float, speed: float, inside: float = INSIDE
):
    """Follow a contour (points on the surface with outward normals) pressing with
    `force` along the normal (paper Sec. III-A, contour): force control along the normal,
    position control along the path, minimum-jerk along the arc length."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s_cum = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(s_cum[-1])
    T = length / speed

    def at(s: float):
        i = int(np.clip(np.searchsorted(s_cum, s, side='right') - 1, 0, len(seg) - 1))
        w = 0.0 if seg[i] == 0 else (s - s_cum[i]) / seg[i]
        p = points[i] + w * (points[i + 1] - points[i])
        n = normals[i] + w * (normals[i + 1] - normals[i])
        n = n / np.linalg.norm(n)
        tangent = (points[i + 1] - points[i]) / max(seg[i], 1e-12)
        return p, n, tangent

    def target(t: float) -> Target:
        sn, ds = minjerk(t / T)
        p, n, tangent = at(sn * length)
        return Target(p - inside * n, orn, tangent * ds * length / T, np.zeros(3), -n, force)

    return Phase(CONTACT, T, target)


def _contour_plan(scene, rng, points, normals, orn, pre_h=None) -> Plan:
    force = _u(rng, 3.5, 10.0)
    speed = _u(rng, 0.02, 0.05)
    n0, n1 = normals[0], normals[-1]
    pre_h = _u(rng, 0.015, 0.03) if pre_h is None else pre_h
    first = min(force, _u(rng, 2.8, 4.0))
    reach = 1.5 * first / scene.robot.gains.k_lin + 0.002
    pre = Key(points[0] + pre_h * n0, orn)
    above = pre.position + [0, 0, max(0.0, 0.05 - pre_h * n0[2])]
    start = _start_key(rng, above, orn)
    touchdown = Key(points[0] - reach * n0, orn, push_dir=-n0, push_force=first)
    inside0 = Key(points[0] - INSIDE * n0, orn, push_dir=-n0, push_force=force)
    path = _path_phase(points, normals, orn, force, speed)
    end_in = Key(points[-1] - INSIDE * n1, orn, push_dir=-n1, push_force=force)
    off = Key(points[-1] + pre_h * n1, orn, push_dir=-n1, push_force=0.0)
    end = Key(
        off.position + np.array([_u(rng, -0.05, 0.05), _u(rng, -0.05, 0.05), _u(rng, 0.07, 0.12)]),
        orn,
    )
    phases = [
        move(APPROACH, start, Key(above, orn), _u(rng, 0.9, 1.5)),
        move(APPROACH, Key(above, orn), pre, _u(rng, 0.3, 0.6)),
        move(
            APPROACH,
            pre.but(push_dir=-n0, push_force=first),
            touchdown,
            (pre_h + reach) / _u(rng, 0.01, 0.025),
            linear=True,
        ),
        move(CONTACT, touchdown, inside0, _u(rng, 0.2, 0.4)),
        path,
        move(RETREAT, end_in, off, _u(rng, 0.3, 0.5)),
        move(RETREAT, off.but(push_dir=None), Key(off.position + [0, 0, 0.04], orn), 0.4),
        move(RETREAT, Key(off.position + [0, 0, 0.04], orn), end, _u(rng, 0.6, 1.0)),
    ]
    return Plan(phases, info={'force': force, 'path': points})


def plan_contour(scene, rng) -> Plan:
    env = scene.env
    if env.kind == 'form':
        return _contour_form(scene, rng)
    if env.kind == 'post':
        return _contour_post(scene, rng)
    return _contour_box_edges(scene, rng)


def _contour_post(scene, rng) -> Plan:
    # Round the side of an upright cylinder, pressing toward its axis just below the top
    # edge: the tool centre point runs on a circle of the post's radius plus the tool's.
    env = scene.env
    tool = scene.tool
    h = tool.size[0] / 2 if tool.shape == 'box' else tool.radius
    r = env.params['radius'] + h
    z = env.params['height'] - _u(rng, 0.015, 0.03)
    a0 = _u(rng, 0, 2 * np.pi)
    th = a0 + np.linspace(0.0, _u(rng, 1.0, 2.2), 60) * (1 if rng.random() < 0.5 else -1)
    normals = np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)])
    points = env.centre + np.column_stack(
        [r * normals[:, 0], r * normals[:, 1], np.full_like(th, z)]
    )
    orn = hand_down(_square_yaw(scene, rng))
    return _contour_plan(scene, rng, points, normals, orn, pre_h=_u(rng, 0.025, 0.04))


def _contour_form(scene, rng) -> Plan:
    # Over the curved top of a half cylinder lying along y: an arc in the x-z plane
    # (the slide stays along a table axis, x).
    env = scene.env
    R = env.params['radius']
    a = _u(rng, 0.5, 0.9)
    th = np.linspace(-a, a, 60) * (1 if rng.random() < 0.5 else -1)
    y = _u(rng, -0.04, 0.04)
    normals = np.column_stack([np.sin(th), np.zeros_like(th), np.cos(th)])
    points = env.centre + np.column_stack([R * np.sin(th), np.full_like(th, y), R * np.cos(th)])
    orn = hand_down(_hand_yaw(scene, rng), _u(rng, 0, 2 * np.pi), _u(rng, 0, 0.15))
    return _contour_plan(scene, rng, points, normals, orn)


def _contour_box_edges(scene, rng) -> Plan:
    # Along two side faces of a box and round the vertical corner between them, pressing
    # sideways below the top edge (slides along the table's axes, docs/simulation.md).
    env = scene.env
    sx, sy, sz = env.params['size']
    tool = scene.tool
    # The tool centre point runs h outside the faces (h: the tool's half width or
    # radius) and round the rounded corner (radius R) on the offset curve: for a round
    # tool an arc of radius R + h about the corner's axis; a square tool (kept parallel
    # to the faces) rides on its own corner, an arc of radius R shifted by h.
    R = env.params['corner_radius']
    if tool.shape == 'box':
        h, rc = tool.size[0] / 2, R
    else:
        h, rc = tool.radius, R + tool.radius
    cx, cy = int(rng.choice([-1, 1])), int(rng.choice([-1, 1]))
    corner = env.centre[:2] + [cx * sx / 2, cy * sy / 2]
    z = sz - _u(rng, 0.015, 0.03)
    d1, d2 = _u(rng, 0.04, 0.08), _u(rng, 0.04, 0.08)
    # Face A has outward normal nA, face B nB; the corner is where they meet.
    nA, nB = np.array([cx, 0.0]), np.array([0.0, cy])
    arc_centre = corner + (h - rc) * (nA + nB)  # on the faces' offset lines at rc
    pts, nrm = [], []
    for s in np.linspace(d1, -(h - rc), 20):  # along A toward the corner
        pts.append(corner + nA * h - nB * s)
        nrm.append(nA)
    for phi in np.linspace(0, np.pi / 2, 20)[1:]:  # round the corner
        n = np.cos(phi) * nA + np.sin(phi) * nB
        pts.append(arc_centre + rc * n)
        nrm.append(n)
    for s in np.linspace(-(h - rc), d2, 20)[1:]:  # along B away from the corner
        pts.append(corner + nB * h - nA * s)
        nrm.append(nB)
    xy, nxy = np.array(pts), np.array(nrm)
    if rng.random() < 0.5:
        xy, nxy = xy[::-1], nxy[::-1]
    points = np.column_stack([xy, np.full(len(xy), z)])
    normals = np.column_stack([nxy, np.zeros(len(nxy))])
    orn = hand_down(_square_yaw(scene, rng))
    return _contour_plan(scene, rng, points, normals, orn, pre_h=_u(rng, 0.025, 0.04))


# ---------------------------------------------------------------------------- insert
def plan_insert(scene, rng) -> Plan:
    # A grasped peg: land beside the hole, slide into it, push to the bottom against
    # one wall, hold, pull out (paper Sec. III-A, insertion).
    env = scene.env
    top, bottom = env.params['top'], env.params['bottom']
    depth = top - bottom
    yaw = _square_yaw(scene, rng)
    orn = hand_down(yaw)
    centre = env.centre + [0, 0, top]
    u = _table_axis(rng)
    if 'rail_axis' in env.params:  # a part on a rail: lean on it along the rail
        u = env.params['rail_axis'] * (1.0 if u.sum() > 0 else -1.0)
    # The first touch lands on the rim on the -u side; the teacher slides the peg along
    # +u until it drops in and leans it on the +u wall (so the wall takes over the
    # contact as the rim lets go), with about f_wall: aiming beyond the wall by
    # f_wall / k makes the lateral spring press with that force.
    miss = -u * _u(rng, 0.007, 0.012)
    f_wall = _u(rng, 3.0, 5.0)
    k_lin = scene.robot.gains.k_lin
    lean = u * (env.params['clearance'] + f_wall / k_lin)
    if 'rail_axis' in env.params:
        # The part gives way along its rail (the peg dropping in shoves it); the teacher
        # feels it go and follows it, leaning on its wall a little lighter than the rail's
        # friction, so the part then stays and the wall keeps the contact.
        f_wall = env.params['rail_friction'] * _u(rng, 0.75, 0.95)
        lean = u * (env.params['clearance'] + f_wall / k_lin)
    f_search = _u(rng, 3.0, 4.5)
    f_insert = _u(rng, 6.0, 14.0)
    reach = 1.5 * f_search / k_lin + 0.002
    pre_h = _u(rng, 0.015, 0.03)
    above = centre + miss + [0, 0, pre_h]
    start = _start_key(rng, above, orn)
    land = Key(centre + miss - [0, 0, reach], orn, push_dir=DOWN, push_force=f_search)
    # Into the hole: leaning on a wall once the peg has dropped in.
    drop = Key(centre + lean - [0, 0, reach], orn, push_dir=DOWN, push_force=f_search)
    down = Key(centre + lean - [0, 0, depth + INSIDE], orn, push_dir=DOWN, push_force=f_insert)
    near_bottom = down.but(
        position=centre + lean - [0, 0, depth - 0.006],
        push_force=f_search + 0.5 * (f_insert - f_search),
    )
    hold_k = down
    out = Key(centre + lean + [0, 0, 0.01], orn)
    clear = Key(centre + [0, 0, pre_h + 0.02], orn)
    end = Key(
        clear.position + np.array([_u(rng, -0.05, 0.05), _u(rng, -0.05, 0.05), _u(rng, 0.05, 0.1)]),
        orn,
    )
    phases = [
        move(APPROACH, start, Key(above, orn), _u(rng, 1.0, 1.6)),
        move(
            APPROACH,
            Key(above, orn, push_dir=DOWN, push_force=f_search),
            land,
            (pre_h + reach) / _u(rng, 0.01, 0.02),
            linear=True,
        ),
        # Feeling for the hole: slow, however fast the teacher moves otherwise.
        move(
            CONTACT,
            land,
            drop,
            float(np.linalg.norm(miss - lean)) / _u(rng, 0.01, 0.015),
            guarded=True,
        ),
        move(CONTACT, drop, near_bottom, (depth - 0.006) / _u(rng, 0.02, 0.04), linear=True),
        # Slow near the bottom: the impact spike grows with the speed (docs/simulation.md).
        move(CONTACT, near_bottom, down, (0.006 + INSIDE) / _u(rng, 0.01, 0.02), linear=True),
        hold(CONTACT, hold_k, _u(rng, 0.5, 1.2)),
        move(
            CONTACT,
            hold_k.but(push_dir=None, push_force=0.0, position=centre + lean - [0, 0, depth]),
            out,
            (depth + 0.01) / _u(rng, 0.02, 0.04),
        ),
        move(RETREAT, out, clear, _u(rng, 0.3, 0.5)),
        move(RETREAT, clear, end, _u(rng, 0.7, 1.2)),
    ]
    plan = Plan(phases, info={'force': f_insert, 'depth': depth, 'bottom_z': bottom, 'top_z': top})
    if 'rail_axis' in env.params:
        axis = env.params['rail_axis']
        plan.follow = _follower(scene.client, env.bodies['hole'], axis, _u(rng, 0.15, 0.3))
    return plan


def _follower(client, body: int, axis: np.ndarray, lag: float):
    """Real time -> offset of the teacher's hand that follows a part on a prismatic rail
    (link 0 of `body`, along `axis`) it feels give way, `lag` seconds behind (a
    first-order lag: following at once shoves the part on and on)."""
    state = {'t': None, 'x': 0.0}

    def offset(t: float) -> np.ndarray:
        last = state['t']
        if last is None or t > last:
            if last is not None:
                q = client.getJointState(body, 0)[0]
                state['x'] += (q - state['x']) * min(1.0, (t - last) / lag)
            state['t'] = t
        return state['x'] * axis

    return offset


def _square_yaw(scene, rng) -> float:
    """A hand yaw that keeps a square tool aligned with the table's axes, near the
    comfortable yaw."""
    y = scene.base_yaw
    return float(np.round(y / (np.pi / 2)) * (np.pi / 2))


# ------------------------------------------------------------------------- hand-over
def plan_hand_over(scene, rng) -> Plan:
    # A person takes hold of the tool (or the gripper) and pulls or pushes on it; the
    # teacher yields a little, then the person lets go (paper Sec. V-A: touching the
    # end-effector, including small position displacements). The environment says how
    # (sim/scenes.yaml): where on the held object, from which elevations, how hard and
    # how quickly; a person's palm presses by contact instead (person_palm).
    env = scene.env
    p = env.params
    orn = hand_down(_hand_yaw(scene, rng), _u(rng, 0, 2 * np.pi), _u(rng, 0, 0.3))
    meet = env.centre + [_u(rng, -0.05, 0.05), _u(rng, -0.05, 0.05), _u(rng, 0.22, 0.38)]
    start = _start_key(rng, meet - [0, 0, 0.1], orn)
    az, el = _u(rng, 0, 2 * np.pi), _u(rng, *p.get('elevation', (-0.3, 0.6)))
    if env.kind == 'person_palm':
        # The person stands across the table from the robot and presses the object
        # toward it or sideways (the palm never reaches in among the arm's links), along
        # a table axis: the palm's constraint limits the force per world axis.
        az = float(np.arctan2(-meet[1], -meet[0])) + _u(rng, -1.2, 1.2)
        az = float(np.round(az / (np.pi / 2)) * (np.pi / 2))
    pull_dir = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
    force = _u(rng, *p.get('force', (5.0, 15.0)))
    t_app = _u(rng, 1.2, 2.0)
    t_wait = _u(rng, 0.2, 0.5)
    t_up = _u(rng, *p.get('rise', (0.2, 0.5)))
    t_hold, t_down = _u(rng, 0.6, 1.8), _u(rng, 0.15, 0.4)
    yield_by = pull_dir * _u(rng, *p.get('yield', (0.005, 0.03)))
    # Where the person holds the object, up from its tip: on the tool (its part out of
    # the fingers) or on the fingers; None is the tool centre point.
    along = None
    if 'grip_along' in p:
        exposed = scene.tool.tcp_offset - 0.116 if scene.tool.held else 0.03
        along = _u(rng, *p['grip_along']) * exposed
    t_on = t_app + t_wait
    k0 = Key(meet, orn)
    k1 = Key(meet + yield_by, orn)
    end = Key(
        meet
        + yield_by
        + np.array([_u(rng, -0.08, 0.08), _u(rng, -0.08, 0.08), _u(rng, -0.05, 0.1)]),
        orn,
    )
    phases = [
        move(APPROACH, start, k0, t_app),
        hold(APPROACH, k0, t_wait),
        move(CONTACT, k0, k1, t_up + t_hold),
        hold(CONTACT, k1, t_down),
        hold(RETREAT, k1, _u(rng, 0.2, 0.4)),
        move(RETREAT, k1, end, _u(rng, 0.8, 1.4)),
    ]
    info = {
        'force': force,
        'pull_dir': pull_dir,
        'pull_start': t_on,
        'pull_hold': (t_on + t_up, t_on + t_up + t_hold),
    }

    def level(tt: float) -> float:
        if tt <= 0 or tt >= t_up + t_hold + t_down:
            return 0.0
        if tt < t_up:
            return tt / t_up
        if tt < t_up + t_hold:
            return 1.0
        return 1.0 - (tt - t_up - t_hold) / t_down

    robot = scene.robot
    if env.kind == 'person_palm':
        # On the bare gripper the palm presses at the fingertips, below the wide hand
        # (pressing its side would twist it).
        at = meet - quat_to_matrix(orn)[:, 2] * (along if scene.tool.held else 0.0)
        return Plan(phases, external=_palm(scene, rng, pull_dir, force, t_on, level, at), info=info)

    def external(t: float):
        s = level(t - t_on)
        if s <= 0.0:
            return []
        if along is None:
            return [(pull_dir * force * s, None)]
        # On the held object's axis, `along` up from the tool centre point.
        return [(pull_dir * force * s, robot.tcp_pos_w - robot.hand_R_w[:, 2] * along)]

    return Plan(phases, external=external, info=info)


def _palm(scene, rng, push_dir, force, t_on, level, at):
    """The person's palm pressing on the held object along `push_dir` (horizontal) with
    up to `force`, at the world point `at`: a force-limited constraint brings the palm
    up to the object, presses, and takes it away. The contact itself is what the
    sensor sums, so nothing is applied by script: the returned `external` only moves
    the palm and always returns []."""
    env = scene.env
    c = scene.client
    tool = scene.tool
    palm, cid = env.bodies['palm'], env.params['palm_constraint']
    d = push_dir
    radius = {'box': np.hypot(*tool.size[:2]) / 2, 'cylinder': tool.radius}.get(tool.shape, 0.03)
    thick = env.params['palm_half'][1]
    orn = list(pb.getQuaternionFromEuler((0.0, 0.0, float(np.arctan2(d[1], d[0])) - np.pi / 2)))
    wait = at - d * (radius + thick + 0.15)
    outside = at - d * (radius + thick + 0.004)
    pressed = at + d * _u(rng, 0.03, 0.05)  # the person aims past the surface
    t_in = _u(rng, 0.5, 0.8)
    weight = env.params['palm_mass'] * 9.81  # the constraint also carries the palm
    c.resetBasePositionAndOrientation(palm, wait.tolist(), orn)
    c.changeConstraint(cid, wait.tolist(), orn, maxForce=5.0)

    def external(t: float):
        tt = t - t_on
        s = level(tt)
        if tt < -t_in:
            target, f_max = wait, 5.0
        elif tt < 0.0:
            a, _ = minjerk(1.0 + tt / t_in)
            target, f_max = wait + a * (outside - wait), 5.0
        elif s > 0.0:
            # The row along the push presses with force * s; the others hold the palm
            # up and in place (its weight is far below any of these limits).
            target, f_max = pressed, max(force * s, 2 * weight)
        else:
            target, f_max = wait, 5.0
        c.changeConstraint(cid, target.tolist(), orn, maxForce=f_max)
        return []

    return external


# ------------------------------------------------------------------------------ push
def plan_push(scene, rng) -> Plan:
    # Shift a loose box over the table with the open gripper (non-prehensile, paper
    # Sec. III-A): the fingers' sides push the box's face along a table axis.
    env = scene.env
    sx, sy, sz = env.params['size']
    u = _table_axis(rng)
    half = sx / 2 if u[0] else sy / 2
    tool = scene.tool
    # The gripper pushes with its open fingers; a grasped bar or cylinder with its side.
    opening = None if tool.held else FINGER_MAX_OPENING
    yaw_u = np.arctan2(u[1], u[0])
    # The hand's x axis along the push (either sign), nearest the comfortable yaw.
    yaw = min((yaw_u + k * np.pi for k in range(-3, 4)), key=lambda y: abs(y - scene.base_yaw))
    orn = hand_down(yaw)
    # Half the pusher's thickness along the push: the fingers', the bar's, the cylinder's.
    finger_half = {'box': tool.size[0] / 2, 'cylinder': tool.radius}.get(tool.shape, 0.01)
    if tool.held:
        # A held tool is often inclined, its tip ahead of the hand (the top leans away
        # from the object, so only the tip's front edge meets it).
        lean = _u(rng, 0.0, 0.35)
        lat = np.cross(UP, u)
        orn = hand_down(yaw, float(np.arctan2(lat[1], lat[0])), -lean)
        finger_half *= np.cos(lean)
    h = _u(rng, 0.012, min(0.022, sz * 0.5)) + env.params.get('floor', 0.0)
    face = env.centre - u * half + [0, 0, h]
    # A cylinder pushed off its centre line turns away: push it nearly through its axis.
    off = 0.004 if env.params.get('shape') == 'cylinder' else 0.015
    lateral = np.cross(UP, u) * _u(rng, -off, off)
    pre = Key(face - u * (finger_half + _u(rng, 0.03, 0.05)) + lateral, orn, opening=opening)
    above = pre.but(position=pre.position + [0, 0, 0.08])
    start = _start_key(rng, above.position, orn, opening)
    dist = _u(rng, 0.08, 0.18)
    pushed = pre.but(position=face - u * finger_half + u * dist + lateral)
    back = pushed.but(position=pushed.position - u * _u(rng, 0.03, 0.05))
    up = back.but(position=back.position + [0, 0, _u(rng, 0.08, 0.12)])
    end = up.but(
        position=up.position
        + np.array([_u(rng, -0.05, 0.05), _u(rng, -0.05, 0.05), _u(rng, 0.0, 0.05)])
    )
    speed = _u(rng, 0.03, 0.07)
    # Up to the box slowly (the impact grows with the speed, docs/simulation.md), then push.
    touch = pre.but(position=face - u * (finger_half - 0.003) + lateral)
    phases = [
        move(APPROACH, start, above, _u(rng, 0.9, 1.4)),
        move(APPROACH, above, pre, _u(rng, 0.6, 0.9)),
        move(
            APPROACH,
            pre,
            touch,
            float(np.linalg.norm(touch.position - pre.position)) / _u(rng, 0.01, 0.02),
            linear=True,
        ),
        move(CONTACT, touch, pushed, 1.875 * dist / speed),  # peak speed of min-jerk: 1.875 x mean
        move(RETREAT, pushed, back, _u(rng, 0.3, 0.5)),
        move(RETREAT, back, up, _u(rng, 0.5, 0.8)),
        move(RETREAT, up, end, _u(rng, 0.4, 0.7)),
    ]
    return Plan(phases, info={'push_dir': u, 'distance': dist})


# ------------------------------------------------------------------------------ turn
def plan_turn(scene, rng) -> Plan:
    # Grasp a tap handle and turn it about its vertical spindle (paper Sec. III-A: turn,
    # valve turning); the spindle's friction is the moment the wrist feels.
    if scene.tool.held:
        return _turn_with_tool(scene, rng, keyed=scene.env.params.get('keyed', False))
    env = scene.env
    c = scene.client
    yaw = _hand_yaw(scene, rng, 0.3)
    # The handle starts aligned with the hand: its long side along the hand's x axis.
    c.resetJointState(env.bodies['valve'], 0, yaw)
    grasp_z = env.params['knob_centre_z'] - 0.006
    axis_pt = env.centre + [0, 0, grasp_z]
    lo, hi = env.params.get('angle', (0.5, 1.4))
    angle = _u(rng, lo, hi) * (1 if rng.random() < 0.5 else -1)
    orn = hand_down(yaw)
    orn_end = quat_mul(axis_angle(UP, angle), orn)
    above = Key(axis_pt + [0, 0, _u(rng, 0.04, 0.06)], orn, opening=FINGER_MAX_OPENING)
    start = _start_key(rng, above.position, orn, FINGER_MAX_OPENING)
    at = Key(axis_pt, orn, opening=FINGER_MAX_OPENING)
    closed = at.but(opening=0.0)
    turned = Key(axis_pt, orn_end, opening=0.0)
    opened = turned.but(opening=FINGER_MAX_OPENING)
    lift = opened.but(position=axis_pt + [0, 0, _u(rng, 0.05, 0.08)])
    end = lift.but(
        position=lift.position
        + np.array([_u(rng, -0.05, 0.05), _u(rng, -0.05, 0.05), _u(rng, 0.02, 0.06)])
    )
    # The fingers are speed limited: closing on the handle takes this long.
    width = env.params['grip_width'] if 'grip_width' in env.params else env.params['knob'][1]
    # A round head's squeeze is balanced (no net force, no moment): a pause after closing
    # on it would leave a gap in the contact; the teacher turns it at once and briskly.
    round_head = env.kind == 'spindle'
    dwell = (0.0, 0.06) if round_head else (0.05, 0.2)
    closing = (FINGER_MAX_OPENING - width) / (2 * FINGER_SPEED)
    phases = [
        move(APPROACH, start, above, _u(rng, 1.0, 1.5)),
        move(APPROACH, above, at, _u(rng, 0.6, 0.9)),
        hold(CONTACT, closed, closing + _u(rng, *dwell)),  # closing on the handle
        move(CONTACT, closed, turned, abs(angle) / _u(rng, 0.5, 1.2), linear=round_head),
        hold(CONTACT, opened, _u(rng, 0.2, 0.4)),  # letting go
        move(RETREAT, opened, lift, _u(rng, 0.4, 0.7)),
        move(RETREAT, lift, end, _u(rng, 0.5, 0.9)),
    ]
    return Plan(phases, info={'angle': angle, 'friction': env.params['friction_torque']})


def _turn_with_tool(scene, rng, keyed: bool = False) -> Plan:
    """Turn with a held tool about the tool's own axis, which is the spindle's (paper Sec.
    III-A: a rotation against a moment). On a dial (`keyed` False): the tip pressed on the
    centre of its rubber face, friction at the tip carrying the moment. As the key of the
    head's drive (a square drive, a screw's slot): seated in it from above and kept there
    with a light push; the drive turns the head like a grasp does (sim/teaching/spindles.py KeyDrive),
    so the wrist feels the spindle's friction about the tool's axis and hardly any force."""
    env = scene.env
    yaw = _hand_yaw(scene, rng, 0.3)
    if keyed:
        # The drive starts lined up with the key the teacher brings: a square drive or a
        # slot across the flat plug's width, along the hand's x axis.
        scene.client.resetJointState(env.bodies['valve'], 0, yaw)
    point = env.centre + [0, 0, env.params['top']]
    lo, hi = env.params['angle']
    angle = _u(rng, lo, hi) * (1 if rng.random() < 0.5 else -1)
    press = _u(rng, *env.params['press'])
    orn = hand_down(yaw)
    orn_end = quat_mul(axis_angle(UP, angle), orn)
    pre_h = _u(rng, 0.015, 0.03)
    start = _start_key(rng, point + pre_h * UP, orn)
    # A dial is landed on lightly and then leaned on; a key goes in with its push.
    first = press if keyed else min(press, _u(rng, 2.8, 4.0))
    phases, touchdown, _ = _guarded_descent(
        scene, point, orn, start, pre_h, first, _u(rng, 1.0, 1.5), _u(rng, 0.01, 0.02)
    )
    pressed = touchdown.but(position=point + INSIDE * DOWN, push_force=press)
    turned = pressed.but(orientation=orn_end)
    lift = turned.but(position=point + pre_h * UP, push_force=0.0)
    end = Key(
        lift.position + np.array([_u(rng, -0.05, 0.05), _u(rng, -0.05, 0.05), _u(rng, 0.04, 0.1)]),
        orn_end,
    )
    on = len(phases)  # a key is in its drive from here until the lift begins
    lean = _u(rng, 0.1, 0.25) if keyed else _u(rng, 0.15, 0.35)  # feeling it seat; leaning on it
    phases += [
        move(CONTACT, touchdown, pressed, lean),
        move(CONTACT, pressed, turned, abs(angle) / _u(rng, 0.5, 1.2)),
        hold(CONTACT, turned, _u(rng, 0.05, 0.2)),
    ]
    off = len(phases)
    phases += [
        move(RETREAT, turned, lift, _u(rng, 0.3, 0.6)),
        move(RETREAT, lift.but(push_dir=None), end, _u(rng, 0.6, 1.0)),
    ]
    plan = Plan(
        phases,
        info={'angle': angle, 'friction': env.params['friction_torque'], 'force': press},
    )
    if keyed:
        plan.coupling = KeyDrive(
            scene.client,
            scene.robot,
            env.bodies['valve'],
            lambda t: on <= plan.phase_at(t)[0] < off,
        )
    return plan


#: skill id -> planner(scene, rng) -> Plan
PLANNERS = {
    'touch': plan_touch,
    'press': plan_press,
    'press_and_slide': plan_press_and_slide,
    'contour': plan_contour,
    'insert': plan_insert,
    'hand_over': plan_hand_over,
    'push': plan_push,
    'turn': plan_turn,
}
