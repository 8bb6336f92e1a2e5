"""Turn by a lever or a crank with the bare gripper (paper Sec. III-A: turn, a rotation
against a moment; Sec. V-A: lever rotations): the handle grasped off its axis and swung
through an arc (a lever: the hand follows the arc and turns with the bar) or wound round
its axis (a crank: the hand moves on a circle, its orientation kept, the handle spinning
on its pin). The joint's friction resists: the force on the hand opposes its motion."""

from __future__ import annotations

import numpy as np

from kroco_ros.core.geometry import axis_angle_quat, quat_mul, quat_to_matrix, rotvec_to_matrix

from ...robot import FINGER_MAX_OPENING, FINGER_SPEED, Target
from ..motion import APPROACH, CONTACT, RETREAT, Key, Phase, Plan, hand_down, hold, minjerk, move
from ..parts import grip_handles
from .primitives import hand_yaw, uniform


def arc(
    kind: str,
    key: Key,
    centre,
    axis,
    angle: float,
    duration: float,
    turn_hand: bool,
    ramp: float | None = None,
) -> Phase:
    """From `key`, round the line through `centre` along unit `axis` by `angle` [rad]: the
    hand's position on the arc, its orientation turned with it (`turn_hand`, a lever) or
    kept (a crank's handle spins on its pin). Minimum-jerk in the angle, or, with `ramp`
    [s], at an even pace reached and left over that long (smoothly)."""
    centre, axis = np.asarray(centre, float), np.asarray(axis, float)
    r0 = key.position - centre
    T = float(duration)
    profile = minjerk if ramp is None else _even_pace(min(float(ramp) / T, 0.25))

    def target(t: float) -> Target:
        s, ds = profile(t / T)
        phi, omega = angle * s, angle * ds / T
        R = rotvec_to_matrix(axis * phi)
        r = R @ r0
        orn = (
            quat_mul(axis_angle_quat(axis, phi), key.orientation) if turn_hand else key.orientation
        )
        return Target(
            centre + r,
            orn,
            omega * np.cross(axis, r),
            omega * axis if turn_hand else np.zeros(3),
            None,
            0.0,
            None,
            key.opening,
        )

    return Phase(kind, T, target)


def _even_pace(a: float):
    """A profile s(tau), ds/dtau on [0, 1]: a constant pace, reached over the first `a`
    of the time and left over the last `a` along a smoothstep of the pace (its
    acceleration continuous)."""
    v = 1.0 / (1.0 - a)  # the even pace: the ramps cover half their time's worth

    def profile(tau: float) -> tuple[float, float]:
        tau = min(max(tau, 0.0), 1.0)
        if tau < a:
            x = tau / a
            return v * a * (x**3 - x**4 / 2), v * (3 * x * x - 2 * x**3)
        if tau > 1.0 - a:
            y = (1.0 - tau) / a
            return 1.0 - v * a * (y**3 - y**4 / 2), v * (3 * y * y - 2 * y**3)
        return v * (a / 2 + tau - a), v

    return profile


def _grasp_and_turn(scene, rng, grasp, orn, width, turn, release_info) -> Plan:
    """Down to `grasp` with the fingers open, close them on the handle (`width` across),
    turn (`turn`: the key closed on the handle -> the turning phase), open, lift, leave."""
    hand_z = quat_to_matrix(orn)[:, 2]  # the hand's approach direction, into the handle
    above = Key(grasp - hand_z * uniform(rng, 0.04, 0.06), orn, opening=FINGER_MAX_OPENING)
    # From further back along the approach (a lever's horizontal axis: from the side),
    # up to 6 cm off it and a little higher.
    side = np.cross(hand_z, rng.normal(size=3))
    side *= uniform(rng, 0.0, 0.06) / max(float(np.linalg.norm(side)), 1e-9)
    back = above.position - hand_z * uniform(rng, 0.05, 0.1) + side
    start = Key(back + [0, 0, uniform(rng, 0.0, 0.04)], orn, opening=FINGER_MAX_OPENING)
    at = Key(grasp, orn, opening=FINGER_MAX_OPENING)
    closed = at.but(opening=0.0)
    turning = turn(closed)
    T = turning.duration
    last = turning.target(T)
    turned = Key(last.position, last.orientation, opening=0.0)
    opened = turned.but(opening=FINGER_MAX_OPENING)
    up = -quat_to_matrix(turned.orientation)[:, 2]
    lift = opened.but(position=turned.position + up * uniform(rng, 0.05, 0.08))
    end = lift.but(
        position=lift.position
        + np.array([uniform(rng, -0.05, 0.05), uniform(rng, -0.05, 0.05), uniform(rng, 0.02, 0.06)])
    )
    # The fingers are speed limited: closing on the handle takes this long; the teacher
    # swings at once (the squeeze on a free handle is balanced: a pause would leave a gap
    # in the contact).
    closing = (FINGER_MAX_OPENING - width) / (2 * FINGER_SPEED)
    # The fingers geared to each other, as a real hand's are, carry the handle's pull
    # across them; a light squeeze is enough (parts.py grip_handles: at 60 N the contact
    # points on a squeezed bar summed to a moment about its axis 6-11 % above its friction
    # on 2 of 4 levers, at 15-25 N within 4 %).
    grip_handles(scene.robot, force=uniform(rng, 15.0, 25.0))
    phases = [
        move(APPROACH, start, above, uniform(rng, 1.0, 1.5)),
        move(APPROACH, above, at, uniform(rng, 0.6, 0.9)),
        # The hand comes to rest round the handle before the fingers close on it (closing
        # on a moving hand stops it in one step: a spike of tens of newtons).
        hold(APPROACH, at, uniform(rng, 0.15, 0.35)),
        hold(CONTACT, closed, closing + uniform(rng, 0.0, 0.06)),  # closing on the handle
        turning,
        hold(CONTACT, opened, uniform(rng, 0.2, 0.4)),  # letting go
        move(RETREAT, opened, lift, uniform(rng, 0.4, 0.7)),
        move(RETREAT, lift, end, uniform(rng, 0.5, 0.9)),
    ]
    return Plan(phases, info=release_info)


def plan_lever(scene, rng) -> Plan:
    """Grasp a lever's bar near its end and swing it through an arc about its axis, the
    hand following the arc and turning with the bar: a lever on a vertical axis from
    above (the hand turns about its own axis), an upright one at its top (the hand,
    pointing down along the bar, tilts with it)."""
    env = scene.env
    p = env.params
    axis, pivot, out = p['axis'], p['pivot'], p['out']
    r = p['length'] - uniform(rng, *p['grip'])  # where the fingers close, from the axis
    amount = uniform(rng, *p['angle'])
    if p['axis_kind'] == 'vertical':
        # Swung in the table's plane: the bar starts where the hand, turned halfway, is
        # comfortable (either way along it).
        dq = amount * (1 if rng.random() < 0.5 else -1)
        yaw0 = hand_yaw(scene, rng, 0.4) - dq / 2
        q0 = yaw0 + (np.pi if rng.random() < 0.5 else 0.0)
        hand = hand_down(yaw0)
    else:
        # An upright lever swung to and fro within its span (from the vertical), grasped
        # at its top, the hand pointing down along it and tilting with it.
        lo, hi = p['span']
        amount = min(amount, hi - lo)
        q0 = uniform(rng, lo, hi - amount)
        dq = amount
        if rng.random() < 0.5:
            q0, dq = q0 + amount, -amount
        # Pointing down along the bar (tilted with it), the fingers closing across the
        # swing: the hand's x along the axis, which points away from the robot, a
        # comfortable yaw (levers.py).
        yaw = float(np.arctan2(axis[1], axis[0]))
        hand = quat_mul(axis_angle_quat(axis, q0), hand_down(yaw))
    scene.client.resetJointState(env.bodies['valve'], 0, q0)
    bar = rotvec_to_matrix(axis * q0) @ out  # the bar's direction now
    grasp = pivot + r * bar
    if p['axis_kind'] == 'vertical':
        # The fingertips a little below the bar's middle (the valve's 6 mm on its 30 mm).
        grasp = grasp - axis * 0.25 * p['thickness']
    duration = abs(dq) * r / uniform(rng, 0.05, 0.11)  # the hand's mean speed on the arc

    def turn(closed: Key) -> Phase:
        return arc(CONTACT, closed, pivot, axis, dq, duration, turn_hand=True)

    info = {
        'angle': dq,
        'friction': p['friction_torque'],
        'lever_arm': r,
        'family_turning': 'lever',
    }
    return _grasp_and_turn(scene, rng, grasp, hand, p['grip_width'], turn, info)


def plan_crank(scene, rng) -> Plan:
    """Grasp a crank's upright handle and wind it round its axis, the hand on a circle
    with its orientation kept (the handle spins on its pin in the fingers)."""
    env = scene.env
    p = env.params
    axis, pivot = p['axis'], p['pivot']
    q = scene.client.getJointState(env.bodies['valve'], 0)[0]
    out = rotvec_to_matrix(axis * q) @ p['out']
    r = p['radius']
    hand = hand_down(hand_yaw(scene, rng, 0.4))
    grasp = pivot + r * out
    # The fingertips 3-4 cm below the handle's top (the palm, 5 cm above them, clears it).
    top = p['handle_bottom'] + p['handle_length']
    grasp[2] = max(top - uniform(rng, 0.03, 0.04), p['handle_bottom'] + 0.008)
    dq = uniform(rng, *p['angle']) * (1 if rng.random() < 0.5 else -1)
    duration = abs(dq) * r / uniform(rng, 0.06, 0.13)

    def turn(closed: Key) -> Phase:
        # Wound at an even pace (a crank's handle spins in the fingers with a balanced
        # squeeze: a slow start would leave a gap in the contact after the grasp).
        centre = [pivot[0], pivot[1], grasp[2]]
        return arc(CONTACT, closed, centre, axis, dq, duration, False, ramp=uniform(rng, 0.15, 0.3))

    info = {
        'angle': dq,
        'friction': p['friction_torque'],
        'lever_arm': r,
        'family_turning': 'crank',
    }
    return _grasp_and_turn(scene, rng, grasp, hand, p['grip_width'], turn, info)
