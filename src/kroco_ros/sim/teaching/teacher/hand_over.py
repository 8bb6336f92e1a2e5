"""Hand-over: a person takes hold of the tool or the gripper and pulls or pushes on it
(paper Sec. V-A), by a force applied by script or by a palm's contact."""

from __future__ import annotations

import numpy as np
import pybullet as pb

from kroco_ros.core.geometry import quat_to_matrix_f

from ..motion import APPROACH, CONTACT, RETREAT, Key, Plan, hand_down, hold, minjerk, move
from .primitives import hand_yaw, start_key, uniform


def plan_hand_over(scene, rng) -> Plan:
    # A person takes hold of the tool (or the gripper) and pulls or pushes on it; the
    # teacher yields a little, then the person lets go (paper Sec. V-A: touching the
    # end-effector, including small position displacements). The environment says how
    # (sim/scenes.yaml): where on the held object, from which elevations, how hard and
    # how quickly; a person's palm presses by contact instead (person_palm).
    env = scene.env
    p = env.params
    orn = hand_down(hand_yaw(scene, rng), uniform(rng, 0, 2 * np.pi), uniform(rng, 0, 0.3))
    meet = env.centre + [
        uniform(rng, -0.05, 0.05),
        uniform(rng, -0.05, 0.05),
        uniform(rng, 0.22, 0.38),
    ]
    start = start_key(rng, meet - [0, 0, 0.1], orn)
    az, el = uniform(rng, 0, 2 * np.pi), uniform(rng, *p.get('elevation', (-0.3, 0.6)))
    if env.kind == 'person_palm':
        # The person stands across the table from the robot and presses the object
        # toward it or sideways (the palm never reaches in among the arm's links), along
        # a table axis: the palm's constraint limits the force per world axis.
        az = float(np.arctan2(-meet[1], -meet[0])) + uniform(rng, -1.2, 1.2)
        az = float(np.round(az / (np.pi / 2)) * (np.pi / 2))
    pull_dir = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
    force = uniform(rng, *p.get('force', (5.0, 15.0)))
    t_app = uniform(rng, 1.2, 2.0)
    t_wait = uniform(rng, 0.2, 0.5)
    t_up = uniform(rng, *p.get('rise', (0.2, 0.5)))
    t_hold, t_down = uniform(rng, 0.6, 1.8), uniform(rng, 0.15, 0.4)
    yield_by = pull_dir * uniform(rng, *p.get('yield', (0.005, 0.03)))
    # Where the person holds the object, up from its tip: on the tool (its part out of
    # the fingers) or on the fingers; None is the tool centre point.
    along = None
    if 'grip_along' in p:
        exposed = scene.tool.tcp_offset - 0.116 if scene.tool.held else 0.03
        along = uniform(rng, *p['grip_along']) * exposed
    t_on = t_app + t_wait
    k0 = Key(meet, orn)
    k1 = Key(meet + yield_by, orn)
    end = Key(
        meet
        + yield_by
        + np.array(
            [uniform(rng, -0.08, 0.08), uniform(rng, -0.08, 0.08), uniform(rng, -0.05, 0.1)]
        ),
        orn,
    )
    phases = [
        move(APPROACH, start, k0, t_app),
        hold(APPROACH, k0, t_wait),
        move(CONTACT, k0, k1, t_up + t_hold),
        hold(CONTACT, k1, t_down),
        hold(RETREAT, k1, uniform(rng, 0.2, 0.4)),
        move(RETREAT, k1, end, uniform(rng, 0.8, 1.4)),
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
        at = meet - np.array(quat_to_matrix_f(orn))[:, 2] * (along if scene.tool.held else 0.0)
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
    pressed = at + d * uniform(rng, 0.03, 0.05)  # the person aims past the surface
    t_in = uniform(rng, 0.5, 0.8)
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
