"""Turn: a rotation against a spindle's friction (paper Sec. III-A), by grasping a
handle or knob, or with a held tool pressed on a dial or seated as a key in a drive; by a
lever or a crank in lever.py."""

from __future__ import annotations

import numpy as np

from kroco_ros.core.geometry import axis_angle_quat, quat_mul

from ...robot import FINGER_MAX_OPENING, FINGER_SPEED
from ..motion import APPROACH, CONTACT, RETREAT, Key, Plan, hand_down, hold, move
from ..spindles import KeyDrive
from .lever import plan_crank, plan_lever
from .primitives import DOWN, INSIDE, UP, guarded_descent, hand_yaw, start_key, uniform


def plan_turn(scene, rng) -> Plan:
    # Grasp a tap handle and turn it about its vertical spindle (paper Sec. III-A: turn,
    # valve turning); the spindle's friction is the moment the wrist feels.
    if scene.env.kind == 'lever':
        return plan_lever(scene, rng)
    if scene.env.kind == 'crank':
        return plan_crank(scene, rng)
    if scene.tool.held:
        return _turn_with_tool(scene, rng, keyed=scene.env.params.get('keyed', False))
    env = scene.env
    c = scene.client
    yaw = hand_yaw(scene, rng, 0.3)
    # The handle starts aligned with the hand: its long side along the hand's x axis.
    c.resetJointState(env.bodies['valve'], 0, yaw)
    grasp_z = env.params['knob_centre_z'] - 0.006
    axis_pt = env.centre + [0, 0, grasp_z]
    lo, hi = env.params.get('angle', (0.5, 1.4))
    angle = uniform(rng, lo, hi) * (1 if rng.random() < 0.5 else -1)
    orn = hand_down(yaw)
    orn_end = quat_mul(axis_angle_quat(UP, angle), orn)
    above = Key(axis_pt + [0, 0, uniform(rng, 0.04, 0.06)], orn, opening=FINGER_MAX_OPENING)
    start = start_key(rng, above.position, orn, FINGER_MAX_OPENING)
    at = Key(axis_pt, orn, opening=FINGER_MAX_OPENING)
    closed = at.but(opening=0.0)
    turned = Key(axis_pt, orn_end, opening=0.0)
    opened = turned.but(opening=FINGER_MAX_OPENING)
    lift = opened.but(position=axis_pt + [0, 0, uniform(rng, 0.05, 0.08)])
    end = lift.but(
        position=lift.position
        + np.array([uniform(rng, -0.05, 0.05), uniform(rng, -0.05, 0.05), uniform(rng, 0.02, 0.06)])
    )
    # The fingers are speed limited: closing on the handle takes this long.
    width = env.params['grip_width'] if 'grip_width' in env.params else env.params['knob'][1]
    # A round head's squeeze is balanced (no net force, no moment): a pause after closing
    # on it would leave a gap in the contact; the teacher turns it at once and briskly.
    round_head = env.kind == 'spindle'
    dwell = (0.0, 0.06) if round_head else (0.05, 0.2)
    closing = (FINGER_MAX_OPENING - width) / (2 * FINGER_SPEED)
    phases = [
        move(APPROACH, start, above, uniform(rng, 1.0, 1.5)),
        move(APPROACH, above, at, uniform(rng, 0.6, 0.9)),
        hold(CONTACT, closed, closing + uniform(rng, *dwell)),  # closing on the handle
        move(CONTACT, closed, turned, abs(angle) / uniform(rng, 0.5, 1.2), linear=round_head),
        hold(CONTACT, opened, uniform(rng, 0.2, 0.4)),  # letting go
        move(RETREAT, opened, lift, uniform(rng, 0.4, 0.7)),
        move(RETREAT, lift, end, uniform(rng, 0.5, 0.9)),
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
    yaw = hand_yaw(scene, rng, 0.3)
    if keyed:
        # The drive starts lined up with the key the teacher brings: a square drive or a
        # slot across the flat plug's width, along the hand's x axis.
        scene.client.resetJointState(env.bodies['valve'], 0, yaw)
    point = env.centre + [0, 0, env.params['top']]
    lo, hi = env.params['angle']
    angle = uniform(rng, lo, hi) * (1 if rng.random() < 0.5 else -1)
    press = uniform(rng, *env.params['press'])
    orn = hand_down(yaw)
    orn_end = quat_mul(axis_angle_quat(UP, angle), orn)
    pre_h = uniform(rng, 0.015, 0.03)
    start = start_key(rng, point + pre_h * UP, orn)
    # A dial is landed on lightly and then leaned on; a key goes in with its push.
    first = press if keyed else min(press, uniform(rng, 2.8, 4.0))
    phases, touchdown, _ = guarded_descent(
        scene, point, orn, start, pre_h, first, uniform(rng, 1.0, 1.5), uniform(rng, 0.01, 0.02)
    )
    pressed = touchdown.but(position=point + INSIDE * DOWN, push_force=press)
    turned = pressed.but(orientation=orn_end)
    lift = turned.but(position=point + pre_h * UP, push_force=0.0)
    end = Key(
        lift.position
        + np.array([uniform(rng, -0.05, 0.05), uniform(rng, -0.05, 0.05), uniform(rng, 0.04, 0.1)]),
        orn_end,
    )
    on = len(phases)  # a key is in its drive from here until the lift begins
    lean = (
        uniform(rng, 0.1, 0.25) if keyed else uniform(rng, 0.15, 0.35)
    )  # feeling it seat; leaning on it
    phases += [
        move(CONTACT, touchdown, pressed, lean),
        move(CONTACT, pressed, turned, abs(angle) / uniform(rng, 0.5, 1.2)),
        hold(CONTACT, turned, uniform(rng, 0.05, 0.2)),
    ]
    off = len(phases)
    phases += [
        move(RETREAT, turned, lift, uniform(rng, 0.3, 0.6)),
        move(RETREAT, lift.but(push_dir=None), end, uniform(rng, 0.6, 1.0)),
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
