"""Pressing on a horizontal surface (paper Sec. III-A), the plan touch, press and
press-and-slide share: a guarded descent, force control along the normal up to the
chosen force, a hold, an optional slide, the lift.
"""

from __future__ import annotations

import numpy as np

from ..motion import CONTACT, RETREAT, Key, Plan, hand_down, hold, move
from .primitives import DOWN, INSIDE, UP, guarded_descent, hand_yaw, start_key, uniform


def press_on_surface(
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
    jitter = np.array([uniform(rng, -0.03, 0.03), uniform(rng, -0.03, 0.03), 0.0])
    if slide:
        # Start the slide so that its middle lies over the surface's centre.
        jitter = jitter * 0.3 - 0.5 * np.sum(slide, axis=0)
    point = env.centre + jitter + [0, 0, top]
    orn = hand_down(hand_yaw(scene, rng), uniform(rng, 0, 2 * np.pi), uniform(rng, 0, tilt_max))
    pre_h = uniform(rng, 0.015, 0.03)
    start = start_key(rng, point, orn)
    first = min(force, uniform(rng, 2.8, 4.0))  # the force the first contact settles at
    phases, touchdown, reach = guarded_descent(
        scene, point, orn, start, pre_h, first, uniform(rng, 1.0, 1.8), approach_speed, give
    )
    # Force control along the normal: the spring pushes with at most k e_n, so aim deep
    # enough for the full force (with the tool's own 1.3 x for styles that press harder).
    inside = inside + 1.3 * force * give
    k = touchdown.but(position=point + max(inside, reach) * DOWN, push_force=force)
    phases.append(move(CONTACT, touchdown, k, ramp))
    phases.append(hold(CONTACT, k, hold_s))
    for d in slide or ():
        k2 = k.but(position=k.position + d)
        phases.append(move(CONTACT, k, k2, float(np.linalg.norm(d)) / uniform(rng, 0.03, 0.07)))
        k = k2
        phases.append(hold(CONTACT, k, uniform(rng, 0.05, 0.3)))
    lift = k.but(position=point + pre_h * UP, push_force=0.0)
    phases.append(move(RETREAT, k, lift, uniform(rng, 0.3, 0.6)))
    end = Key(
        lift.position
        + np.array(
            [uniform(rng, -0.06, 0.06), uniform(rng, -0.06, 0.06), uniform(rng, 0.06, 0.12)]
        ),
        orn,
    )
    phases.append(move(RETREAT, lift.but(push_dir=None), end, uniform(rng, 0.8, 1.4)))
    return Plan(phases, info={'contact_point': point, 'force': force})


def max_tilt(scene) -> float:
    """How far the hand may lean from the vertical on a surface with the scene's tool [rad]."""
    # Different tool frames (paper Sec. V-A): a held tool may lean up to 30 deg; the bare
    # gripper 20 deg (further, the hand's edge meets the surface before the fingertips).
    return 0.35 if scene.tool.shape == 'none' else 0.52


def drawn_press(scene, rng, force, ramp, hold_s, approach_speed, **kw) -> Plan:
    """`press_on_surface` with force, ramp, hold and approach speed drawn, in this order,
    from the [lo, hi] ranges given."""
    return press_on_surface(
        scene,
        rng,
        force=uniform(rng, *force),
        ramp=uniform(rng, *ramp),
        hold_s=uniform(rng, *hold_s),
        approach_speed=uniform(rng, *approach_speed),
        **kw,
    )
