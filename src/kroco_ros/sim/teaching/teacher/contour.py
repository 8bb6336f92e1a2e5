"""Contour: following a curved or cornered surface while pressing along its normal
(paper Sec. III-A): over a form's curved top, round a post, along a box's edges (family
`path`: straight), round the side of a block with a free-form outline (free_form)."""

from __future__ import annotations

import numpy as np

from ...robot import Target
from ..environments import outline
from ..motion import APPROACH, CONTACT, RETREAT, Key, Phase, Plan, hand_down, minjerk, move
from .primitives import INSIDE, hand_yaw, square_yaw, start_key, uniform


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
    force = uniform(rng, 3.5, 10.0)
    speed = uniform(rng, 0.02, 0.05)
    n0, n1 = normals[0], normals[-1]
    pre_h = uniform(rng, 0.015, 0.03) if pre_h is None else pre_h
    first = min(force, uniform(rng, 2.8, 4.0))
    reach = 1.5 * first / scene.robot.gains.k_lin + 0.002
    pre = Key(points[0] + pre_h * n0, orn)
    above = pre.position + [0, 0, max(0.0, 0.05 - pre_h * n0[2])]
    start = start_key(rng, above, orn)
    touchdown = Key(points[0] - reach * n0, orn, push_dir=-n0, push_force=first)
    inside0 = Key(points[0] - INSIDE * n0, orn, push_dir=-n0, push_force=force)
    path = _path_phase(points, normals, orn, force, speed)
    end_in = Key(points[-1] - INSIDE * n1, orn, push_dir=-n1, push_force=force)
    off = Key(points[-1] + pre_h * n1, orn, push_dir=-n1, push_force=0.0)
    end = Key(
        off.position
        + np.array(
            [uniform(rng, -0.05, 0.05), uniform(rng, -0.05, 0.05), uniform(rng, 0.07, 0.12)]
        ),
        orn,
    )
    phases = [
        move(APPROACH, start, Key(above, orn), uniform(rng, 0.9, 1.5)),
        move(APPROACH, Key(above, orn), pre, uniform(rng, 0.3, 0.6)),
        move(
            APPROACH,
            pre.but(push_dir=-n0, push_force=first),
            touchdown,
            (pre_h + reach) / uniform(rng, 0.01, 0.025),
            linear=True,
        ),
        move(CONTACT, touchdown, inside0, uniform(rng, 0.2, 0.4)),
        path,
        move(RETREAT, end_in, off, uniform(rng, 0.3, 0.5)),
        move(RETREAT, off.but(push_dir=None), Key(off.position + [0, 0, 0.04], orn), 0.4),
        move(RETREAT, Key(off.position + [0, 0, 0.04], orn), end, uniform(rng, 0.6, 1.0)),
    ]
    return Plan(phases, info={'force': force, 'path': points})


def plan_contour(scene, rng) -> Plan:
    env = scene.env
    if env.kind == 'form':
        return _contour_form(scene, rng)
    if env.kind == 'post':
        return _contour_post(scene, rng)
    if env.kind == 'free_form':
        return _contour_free_form(scene, rng)
    return _contour_box_edges(scene, rng)


def _contour_post(scene, rng) -> Plan:
    # Round the side of an upright cylinder, pressing toward its axis just below the top
    # edge: the tool centre point runs on a circle of the post's radius plus the tool's.
    env = scene.env
    tool = scene.tool
    h = tool.size[0] / 2 if tool.shape == 'box' else tool.radius
    r = env.params['radius'] + h
    z = env.params['height'] - uniform(rng, 0.015, 0.03)
    a0 = uniform(rng, 0, 2 * np.pi)
    th = a0 + np.linspace(0.0, uniform(rng, 1.0, 2.2), 60) * (1 if rng.random() < 0.5 else -1)
    normals = np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)])
    points = env.centre + np.column_stack(
        [r * normals[:, 0], r * normals[:, 1], np.full_like(th, z)]
    )
    orn = hand_down(square_yaw(scene, rng))
    return _contour_plan(scene, rng, points, normals, orn, pre_h=uniform(rng, 0.025, 0.04))


def _contour_free_form(scene, rng) -> Plan:
    # Round the side of a block with a free-form outline, pressing toward its inside just
    # below the top edge along the outline's normal, which turns as the outline's
    # curvature varies: the tool centre point runs on the outline offset by the tool's
    # radius (a square tool by its half width: force control along the normal takes up
    # the rest, as round the post).
    env = scene.env
    p = env.params
    tool = scene.tool
    h = tool.size[0] / 2 if tool.shape == 'box' else tool.radius
    pts, nrm = outline(p['radius'], p['harmonics'], 720)
    if rng.random() < 0.5:  # clockwise
        pts, nrm = pts[::-1], nrm[::-1]
    k = int(rng.integers(len(pts)))
    pts, nrm = np.roll(pts, -k, axis=0), np.roll(nrm, -k, axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    along = np.linspace(0.0, uniform(rng, 0.12, 0.25), 80)  # arc length followed [m]
    idx = np.searchsorted(s, along).clip(0, len(pts) - 1)
    z = p['height'] - uniform(rng, 0.015, 0.03)
    xy = env.centre[:2] + pts[idx] + h * nrm[idx]
    points = np.column_stack([xy, np.full(len(idx), z)])
    normals = np.column_stack([nrm[idx], np.zeros(len(idx))])
    orn = hand_down(square_yaw(scene, rng))
    plan = _contour_plan(scene, rng, points, normals, orn, pre_h=uniform(rng, 0.025, 0.04))
    plan.info['family_path'] = 'free_form'
    return plan


def _contour_form(scene, rng) -> Plan:
    # Over the curved top of a half cylinder lying along y: an arc in the x-z plane
    # (the slide stays along a table axis, x).
    env = scene.env
    R = env.params['radius']
    a = uniform(rng, 0.5, 0.9)
    th = np.linspace(-a, a, 60) * (1 if rng.random() < 0.5 else -1)
    y = uniform(rng, -0.04, 0.04)
    normals = np.column_stack([np.sin(th), np.zeros_like(th), np.cos(th)])
    points = env.centre + np.column_stack([R * np.sin(th), np.full_like(th, y), R * np.cos(th)])
    orn = hand_down(hand_yaw(scene, rng), uniform(rng, 0, 2 * np.pi), uniform(rng, 0, 0.15))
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
    z = sz - uniform(rng, 0.015, 0.03)
    d1, d2 = uniform(rng, 0.04, 0.08), uniform(rng, 0.04, 0.08)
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
    orn = hand_down(square_yaw(scene, rng))
    return _contour_plan(scene, rng, points, normals, orn, pre_h=uniform(rng, 0.025, 0.04))
