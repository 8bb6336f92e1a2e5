"""Pressing on a horizontal surface (paper Sec. III-A), the plan touch, press and
press-and-slide share: a guarded descent, force control along the normal up to the
chosen force, a hold, an optional slide, the lift.
"""

from __future__ import annotations

import numpy as np

from ..motion import CONTACT, RETREAT, Key, Plan, hand_down, hold, move
from .primitives import DOWN, INSIDE, UP, guarded_descent, hand_yaw, start_key, uniform

#: How far off the spot a searching teacher lands [m], and how fast they feel their way
#: to it [m/s] (the search family, sim/scenes.yaml `families`).
SEARCH_DISTANCE = (0.015, 0.035)
SEARCH_SPEED = (0.01, 0.02)


def press_on_surface(
    scene,
    rng,
    force,
    ramp,
    hold_s,
    approach_speed,
    slide=None,
    tilt_max=0.35,
    inside=INSIDE,
    search=None,
) -> Plan:
    """Touch, press or press-and-slide on a horizontal surface (paper Sec. III-A), laid on
    a tilted one (a wall, an incline) by `on_surface`.

    slide: None or a list of displacement vectors (along the table's axes) to slide
    through while pressing with `force`. search: None or the displacement (along a table
    axis) the hand slides lightly, from where it lands, to the spot it then touches or
    presses (`search_offset`).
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
    # A search (the family): the hand lands a little off, nearer the surface's centre (so
    # on it), and feels its way to the spot.
    if search is not None and float(search @ jitter) < 0.0:
        search = -search
    land = point if search is None else point - search
    start = start_key(rng, land, orn)
    first = min(force, uniform(rng, 2.8, 4.0))  # the force the first contact settles at
    phases, touchdown, reach = guarded_descent(
        scene, land, orn, start, pre_h, first, uniform(rng, 1.0, 1.8), approach_speed, give
    )
    if search is not None:
        # Feeling along the surface for the edge or the button, lightly (the first
        # contact's force) and slowly, however fast the teacher moves otherwise.
        assert scene.family_rng is not None  # a search is a family: it has its stream
        at = touchdown.but(position=touchdown.position + search)
        speed = uniform(scene.family_rng, *SEARCH_SPEED)
        phases.append(
            move(CONTACT, touchdown, at, float(np.linalg.norm(search)) / speed, guarded=True)
        )
        touchdown = at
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
    info = {'contact_point': point, 'force': force}
    if search is not None:
        info['search_start'] = land
    return on_surface(env, Plan(phases, info=info))


def on_surface(env, plan: Plan) -> Plan:
    """A plan made on a level table laid on the environment's surface, if it is tilted
    (a wall, an incline: its `frame`): every target turns with it, so the hand follows the
    surface, presses along its normal and slides along its own axes (the surface family)."""
    frame = env.params.get('frame')
    if frame is None:
        return plan
    plan.phases = [frame.phase(p) for p in plan.phases]
    for k in ('contact_point', 'search_start'):
        if k in plan.info:
            plan.info[k] = frame.point(plan.info[k])
    plan.info['normal'] = frame.R @ UP
    return plan


def search_offset(scene) -> np.ndarray | None:
    """How a searching teacher (the `search` family) feels for the spot: the displacement
    from where the hand lands to the spot, along a table axis, 1.5-3.5 cm (its sign is
    turned by `press_on_surface`, so the hand lands nearer the surface's centre). None
    without a search. Drawn from the family stream."""
    if scene.families.get('search', 'none') != 'search':
        return None
    fam = scene.family_rng
    axis = np.eye(3)[int(fam.integers(2))]
    return axis * uniform(fam, *SEARCH_DISTANCE)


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
        search=search_offset(scene),
        force=uniform(rng, *force),
        ramp=uniform(rng, *ramp),
        hold_s=uniform(rng, *hold_s),
        approach_speed=uniform(rng, *approach_speed),
        **kw,
    )
