"""Push: a loose object shifted over the table with the open gripper or a held tool's
side (non-prehensile, paper Sec. III-A)."""

from __future__ import annotations

import numpy as np

from ...robot import FINGER_MAX_OPENING
from ..motion import APPROACH, CONTACT, RETREAT, Key, Plan, hand_down, move
from .primitives import UP, start_key, table_axis, uniform


def plan_push(scene, rng) -> Plan:
    # Shift a loose box over the table with the open gripper (non-prehensile, paper
    # Sec. III-A): the fingers' sides push the box's face along a table axis.
    env = scene.env
    sx, sy, sz = env.params['size']
    u = table_axis(rng)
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
        lean = uniform(rng, 0.0, 0.35)
        lat = np.cross(UP, u)
        orn = hand_down(yaw, float(np.arctan2(lat[1], lat[0])), -lean)
        finger_half *= np.cos(lean)
    h = uniform(rng, 0.012, min(0.022, sz * 0.5)) + env.params.get('floor', 0.0)
    face = env.centre - u * half + [0, 0, h]
    # A cylinder pushed off its centre line turns away: push it nearly through its axis.
    off = 0.004 if env.params.get('shape') == 'cylinder' else 0.015
    lateral = np.cross(UP, u) * uniform(rng, -off, off)
    pre = Key(face - u * (finger_half + uniform(rng, 0.03, 0.05)) + lateral, orn, opening=opening)
    above = pre.but(position=pre.position + [0, 0, 0.08])
    start = start_key(rng, above.position, orn, opening)
    dist = uniform(rng, 0.08, 0.18)
    pushed = pre.but(position=face - u * finger_half + u * dist + lateral)
    back = pushed.but(position=pushed.position - u * uniform(rng, 0.03, 0.05))
    up = back.but(position=back.position + [0, 0, uniform(rng, 0.08, 0.12)])
    end = up.but(
        position=up.position
        + np.array([uniform(rng, -0.05, 0.05), uniform(rng, -0.05, 0.05), uniform(rng, 0.0, 0.05)])
    )
    speed = uniform(rng, 0.03, 0.07)
    # Up to the box slowly (the impact grows with the speed, docs/simulation.md), then push.
    touch = pre.but(position=face - u * (finger_half - 0.003) + lateral)
    phases = [
        move(APPROACH, start, above, uniform(rng, 0.9, 1.4)),
        move(APPROACH, above, pre, uniform(rng, 0.6, 0.9)),
        move(
            APPROACH,
            pre,
            touch,
            float(np.linalg.norm(touch.position - pre.position)) / uniform(rng, 0.01, 0.02),
            linear=True,
        ),
        move(CONTACT, touch, pushed, 1.875 * dist / speed),  # peak speed of min-jerk: 1.875 x mean
        move(RETREAT, pushed, back, uniform(rng, 0.3, 0.5)),
        move(RETREAT, back, up, uniform(rng, 0.5, 0.8)),
        move(RETREAT, up, end, uniform(rng, 0.4, 0.7)),
    ]
    return Plan(phases, info={'push_dir': u, 'distance': dist})
