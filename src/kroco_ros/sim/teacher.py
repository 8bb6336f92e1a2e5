"""The scripted teacher: one randomised demonstration plan per skill (paper Sec. III-A).

Every plan is approach in free motion, the contact interaction, retreat. The teacher's
hand guides the compliant robot through impedance targets; along a surface normal it
limits the pushing force (force control), the way a person presses with a chosen force.
All positions are in the world (table) frame; `scene.env` says where things are.
"""
from __future__ import annotations

import numpy as np

from .motion import APPROACH, CONTACT, RETREAT, Key, Plan, axis_angle, hand_down, hold, move
from .robot import FINGER_MAX_OPENING, quat_mul

UP = np.array([0.0, 0.0, 1.0])
DOWN = -UP
INSIDE = 0.02      # how far beyond a surface the teacher aims when pressing [m]


def _u(rng, lo, hi) -> float:
    return float(rng.uniform(lo, hi))


def _hand_yaw(scene, rng, spread=0.4) -> float:
    # Near the yaw of the robot's rest posture, so the wrist stays comfortable.
    return scene.base_yaw + _u(rng, -spread, spread)


def _start_key(rng, above: np.ndarray, orn, opening=None) -> Key:
    off = np.array([_u(rng, -0.08, 0.08), _u(rng, -0.08, 0.08), _u(rng, 0.08, 0.16)])
    return Key(above + off, orn, opening=opening)


def _table_axis(rng) -> np.ndarray:
    """A direction along one of the table's axes (slides stay on them: SIM_NOTES)."""
    k = int(rng.integers(4))
    return np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]][k], dtype=float)


def _press_on_surface(scene, rng, force, ramp, hold_s, approach_speed, slide=None,
                      tilt_max=0.35, inside=INSIDE) -> Plan:
    """Touch, press or press-and-slide on a horizontal surface (paper Sec. III-A).

    slide: None or a list of displacement vectors (along the table's axes) to slide
    through while pressing with `force`.
    """
    env = scene.env
    top = float(env.params.get('top', 0.0))
    jitter = np.array([_u(rng, -0.03, 0.03), _u(rng, -0.03, 0.03), 0.0])
    if slide:
        # Start the slide so that its middle lies over the surface's centre.
        jitter = jitter * 0.3 - 0.5 * np.sum(slide, axis=0)
    point = env.centre + jitter + [0, 0, top]
    orn = hand_down(_hand_yaw(scene, rng), _u(rng, 0, 2 * np.pi), _u(rng, 0, tilt_max))
    pre_h = _u(rng, 0.015, 0.03)
    start = _start_key(rng, point, orn)
    pre = Key(point + pre_h * UP, orn)
    first = min(force, _u(rng, 2.8, 4.0))      # the force the first contact settles at
    # Descend slowly until just past the surface (the spring then pushes with `first`),
    # then aim deeper while the force is built up.
    reach = 1.5 * first / scene.robot.gains.k_lin + 0.002
    touchdown = Key(point + reach * DOWN, orn, push_dir=DOWN, push_force=first)
    phases = [
        move(APPROACH, start, pre, _u(rng, 1.0, 1.8)),
        move(APPROACH, pre.but(push_dir=DOWN, push_force=first), touchdown,
             (pre_h + reach) / approach_speed, linear=True),
    ]
    k = touchdown.but(position=point + max(inside, reach) * DOWN, push_force=force)
    phases.append(move(CONTACT, touchdown, k, ramp))
    phases.append(hold(CONTACT, k, hold_s))
    for d in slide or ():
        k2 = k.but(position=k.position + d)
        phases.append(move(CONTACT, k, k2, np.linalg.norm(d) / _u(rng, 0.03, 0.07)))
        k = k2
        phases.append(hold(CONTACT, k, _u(rng, 0.05, 0.3)))
    lift = k.but(position=point + pre_h * UP, push_force=0.0)
    phases.append(move(RETREAT, k, lift, _u(rng, 0.3, 0.6)))
    end = Key(lift.position + np.array([_u(rng, -0.06, 0.06), _u(rng, -0.06, 0.06),
                                        _u(rng, 0.06, 0.12)]), orn)
    phases.append(move(RETREAT, lift.but(push_dir=None), end, _u(rng, 0.8, 1.4)))
    return Plan(phases, info={'contact_point': point, 'force': force})


def plan_touch(scene, rng) -> Plan:
    # A slight contact: the force stays low and is released almost at once.
    return _press_on_surface(scene, rng, force=_u(rng, 3.0, 5.0), ramp=_u(rng, 0.05, 0.15),
                             hold_s=_u(rng, 0.05, 0.35), approach_speed=_u(rng, 0.01, 0.02),
                             inside=0.006)


def plan_press(scene, rng) -> Plan:
    # A desired force level, built up, held and released.
    return _press_on_surface(scene, rng, force=_u(rng, 8.0, 25.0), ramp=_u(rng, 0.3, 0.8),
                             hold_s=_u(rng, 0.8, 2.5), approach_speed=_u(rng, 0.01, 0.025))


def plan_press_and_slide(scene, rng) -> Plan:
    # A normal force kept while sliding along the surface (polishing): one or two strokes.
    u = _table_axis(rng)
    length = _u(rng, 0.08, 0.18)
    strokes = [u * length] if rng.random() < 0.6 else [u * length, -u * length * _u(rng, 0.6, 1.0)]
    return _press_on_surface(scene, rng, force=_u(rng, 5.0, 15.0), ramp=_u(rng, 0.2, 0.5),
                             hold_s=_u(rng, 0.1, 0.4), approach_speed=_u(rng, 0.01, 0.025),
                             slide=strokes, tilt_max=0.15)


PLANNERS = {
    'touch': plan_touch,
    'press': plan_press,
    'press_and_slide': plan_press_and_slide,
}
