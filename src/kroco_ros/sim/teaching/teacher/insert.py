"""Insert: a grasped peg into a hole, found by feel (paper Sec. III-A, insertion); then
pulled out (family `ending`: withdrawn) or let go in the hole (let_go)."""

from __future__ import annotations

import itertools

import numpy as np

from ...robot import FINGER_MAX_OPENING
from ..motion import APPROACH, CONTACT, RETREAT, Key, Plan, hand_down, hold, move
from .primitives import DOWN, INSIDE, square_yaw, start_key, table_axis, uniform

#: How far along the rim a searching teacher (the search family) slides the peg before
#: it comes to the side where it goes in [m].
SEARCH_RIM = (0.02, 0.06)
LOOSE_LEAN = 1.6  # measured: at 1, 2 of 8 let-go inserts lost the wall for > 0.25 s on the way down


def plan_insert(scene, rng) -> Plan:
    # A grasped peg: land beside the hole, slide into it, push to the bottom against
    # one wall, hold, pull out (paper Sec. III-A, insertion).
    env = scene.env
    top, bottom = env.params['top'], env.params['bottom']
    depth = top - bottom
    yaw = square_yaw(scene, rng)
    orn = hand_down(yaw)
    centre = env.centre + [0, 0, top]
    u = table_axis(rng)
    if 'rail_axis' in env.params:  # a part on a rail: lean on it along the rail
        u = env.params['rail_axis'] * (1.0 if u.sum() > 0 else -1.0)
    # The first touch lands on the rim on the -u side; the teacher slides the peg along
    # +u until it drops in and leans it on the +u wall (so the wall takes over the
    # contact as the rim lets go), with about f_wall: aiming beyond the wall by
    # f_wall / k makes the lateral spring press with that force.
    miss = -u * uniform(rng, 0.007, 0.012)
    f_wall = uniform(rng, 3.0, 5.0)
    k_lin = scene.robot.gains.k_lin
    lean = u * (env.params['clearance'] + f_wall / k_lin)
    if 'rail_axis' in env.params:
        # The part gives way along its rail (the peg dropping in shoves it); the teacher
        # feels it go and follows it, leaning on its wall a little lighter than the rail's
        # friction, so the part then stays and the wall keeps the contact.
        f_wall = env.params['rail_friction'] * uniform(rng, 0.75, 0.95)
        lean = u * (env.params['clearance'] + f_wall / k_lin)
    if scene.tool.loose:
        # A peg held by the fingers alone tilts in them under the lean, which takes up part
        # of the spring's reach: the teacher aims LOOSE_LEAN times as far to lean as hard.
        lean = u * (env.params['clearance'] + LOOSE_LEAN * f_wall / k_lin)
    f_search = uniform(rng, 3.0, 4.5)
    f_insert = uniform(rng, 6.0, 14.0)
    reach = 1.5 * f_search / k_lin + 0.002
    pre_h = uniform(rng, 0.015, 0.03)
    above = centre + miss + [0, 0, pre_h]
    start = start_key(rng, above, orn)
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
        clear.position
        + np.array([uniform(rng, -0.05, 0.05), uniform(rng, -0.05, 0.05), uniform(rng, 0.05, 0.1)]),
        orn,
    )
    # The search family: the peg is set down on the block beside the hole and slid round
    # it along the rim, then in (sim/scenes.yaml `families`; the plan's other draws stay).
    ring = _search_ring(scene, u, land) if scene.families.get('search') == 'search' else []
    approach_s, descent_speed = uniform(rng, 1.0, 1.6), uniform(rng, 0.01, 0.02)
    feel_speed = uniform(rng, 0.01, 0.015)
    if ring:
        shift = ring[0].position - land.position
        start, above = start.but(position=start.position + shift), above + shift
    phases = [
        move(APPROACH, start, Key(above, orn), approach_s),
        move(
            APPROACH,
            Key(above, orn, push_dir=DOWN, push_force=f_search),
            ring[0] if ring else land,
            (pre_h + reach) / descent_speed,
            linear=True,
        ),
    ]
    # Feeling for the hole: slow (guarded), however fast the teacher moves otherwise.
    for a, b in itertools.pairwise(ring):  # along the rim
        phases.append(
            move(
                CONTACT,
                a,
                b,
                float(np.linalg.norm(b.position - a.position)) / feel_speed,
                guarded=True,
            )
        )
    phases += [
        move(
            CONTACT,
            land,
            drop,
            float(np.linalg.norm(miss - lean)) / feel_speed,
            guarded=True,
        ),
        move(CONTACT, drop, near_bottom, (depth - 0.006) / uniform(rng, 0.02, 0.04), linear=True),
        # Slow near the bottom: the impact spike grows with the speed (docs/simulation.md).
        move(CONTACT, near_bottom, down, (0.006 + INSIDE) / uniform(rng, 0.01, 0.02), linear=True),
        hold(CONTACT, hold_k, uniform(rng, 0.5, 1.2)),
    ]
    info = {'force': f_insert, 'depth': depth, 'bottom_z': bottom, 'top_z': top}
    if scene.tool.loose:  # family `ending`: let_go, the peg left in the hole
        phases += _let_go(scene, rng, hold_k, centre + u * env.params['clearance'] - [0, 0, depth])
        info.update(release_phase=len(phases) - 3, family_ending='let_go')
    else:
        phases += [
            move(
                CONTACT,
                hold_k.but(push_dir=None, push_force=0.0, position=centre + lean - [0, 0, depth]),
                out,
                (depth + 0.01) / uniform(rng, 0.02, 0.04),
            ),
            move(RETREAT, out, clear, uniform(rng, 0.3, 0.5)),
            move(RETREAT, clear, end, uniform(rng, 0.7, 1.2)),
        ]
    if ring:
        info['search_path'] = np.array([k.position for k in ring] + [drop.position])
    plan = Plan(phases, info=info)
    if 'rail_axis' in env.params:
        axis = env.params['rail_axis']
        plan.follow = _follower(scene.client, env.bodies['hole'], axis, uniform(rng, 0.15, 0.3))
    return plan


def _let_go(scene, rng, pressed: Key, home: np.ndarray) -> list:
    """The peg home (its tip at `home`, against the wall it leaned on): ease off to a
    light push, with nothing sideways, open the fingers and leave the peg where it is,
    the empty hand lifted along it until the fingertips clear its top, then away. The
    last three phases: letting go, the lift, away."""
    k_lin = scene.robot.gains.k_lin
    light = uniform(rng, 2.8, 3.5)
    # Aimed just beyond the peg's rest: once the fingers let go the hand sinks no further
    # than that before its spring stops pushing.
    eased = pressed.but(position=home - [0, 0, light / k_lin + 0.0005], push_force=light)
    released = eased.but(opening=FINGER_MAX_OPENING)
    tool = scene.tool
    # The fingertips (0.116 m from the flange) clear the peg's top (at `top`) by 2-4 cm.
    lift = 0.116 - tool.top + uniform(rng, 0.02, 0.04)
    up = Key(home + [0, 0, lift], pressed.orientation, opening=FINGER_MAX_OPENING)
    end = Key(
        up.position
        + np.array(
            [uniform(rng, -0.05, 0.05), uniform(rng, -0.05, 0.05), uniform(rng, 0.04, 0.08)]
        ),
        pressed.orientation,
        opening=FINGER_MAX_OPENING,
    )
    return [
        move(CONTACT, pressed, eased, uniform(rng, 0.2, 0.4)),  # easing off
        hold(CONTACT, released, uniform(rng, 0.6, 0.8)),  # the fingers open (0.55 s)
        move(
            RETREAT,
            released.but(position=home, push_dir=None, push_force=0.0),
            up,
            uniform(rng, 0.5, 0.8),
        ),
        move(RETREAT, up, end, uniform(rng, 0.6, 1.0)),
    ]


def _search_ring(scene, u: np.ndarray, land: Key) -> list[Key]:
    """The keys of a search round the hole (the search family), ending on the rim where
    the plain plan lands (`land`, on the -u side): set down on the middle of the block's
    rim beside the hole, 2-6 cm along it from there, slid along the rim (legs along the
    table's axes, so Bullet's friction is right; round a corner or not) and then back
    on to `land`, from where the plain plan slides the peg in. Drawn from the family stream.
    The rim is read from the hole body's bounds, whatever builds it."""
    env, c, fam = scene.env, scene.client, scene.family_rng
    link = 0 if 'rail_friction' in env.params else -1  # the carriage, not its rail
    lo, hi = (np.array(v) for v in c.getAABB(env.bodies['hole'], link))
    centre = env.centre
    inner = np.array(env.params['half_widths'])  # the hole's half widths along x, y
    outer = np.minimum(hi[:2] - centre[:2], centre[:2] - lo[:2])
    mid = (inner + outer) / 2  # the middle of the rim round the hole
    z = land.position[2]
    k = int(np.argmax(np.abs(u[:2])))  # the axis the peg goes in along
    sign = float(np.sign(u[k]))
    # The rim's rectangle, walked from the middle of its -u side (where the peg goes in),
    # either way round: its corners in order.
    m = np.zeros(2)
    m[k] = -sign * mid[k]
    turn = 1.0 if fam.random() < 0.5 else -1.0
    j = 1 - k
    corners = [m]
    for dk, dj in ((0, 1), (2, 1), (2, -1), (0, -1)):  # round the rectangle
        p = np.zeros(2)
        p[k] = -sign * mid[k] + sign * dk * mid[k]
        p[j] = turn * dj * mid[j]
        corners.append(p)
    # Walk back from m along the rim the drawn distance: the landing point and the keys.
    dist = uniform(fam, *SEARCH_RIM)
    path = [corners[0]]
    left = dist
    for a, b in itertools.pairwise(corners):
        seg = float(np.linalg.norm(b - a))
        if left <= seg:
            path.append(a + (b - a) * left / seg)
            break
        path.append(b)
        left -= seg
    path = path[::-1]  # from the landing point round to m
    keys = [land.but(position=np.array([centre[0] + p[0], centre[1] + p[1], z])) for p in path]
    # ...and on to where the plain plan lands, partly over the hole: from there it drops
    # in as the plain one does (a slower slide over the edge would float the peg in the
    # hole for a moment, off every wall).
    return [*keys, land]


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
