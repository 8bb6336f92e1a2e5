"""The simulator's physics per skill, against first principles (issue 19): the sign of the
environment's work and power on the robot, the direction of the contact force and the
contact's duration, as markdown tables for docs/simulation.md.

Each demonstration is simulated as the dataset's are (trimmed: from a little before the
plan can touch to a little after the last contact) and sensed at every physics step, with
PyBullet's contact points as the ground truth beside the published wrench
(sim/teaching/audit.py). The sensor's bias and noise are off.

    .venv/bin/python bench/sim_physics_table.py [--per-skill N] [--seed S] [--skills ...]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src'))

from kroco_ros.core.skills import SKILLS
from kroco_ros.sim.teaching.audit import Audit, audit
from kroco_ros.sim.teaching.session import Demonstration

# What first principles say, per skill: the environment's work on the robot over the
# demonstration; its mean power in the skill's main contact phase (MAIN); the direction
# of the force on the robot; the contact's duration the teacher's plan asks for
# (docs/simulation.md, the scripted teacher).
EXPECTED = {
    'touch': ('<= 0, about 0', '< 0: loading', '+n: the surface pushes back', 'short: < 1.5 s'),
    'press': ('<= 0, about 0', '<= 0: loading, holding', '+n, 8-25 N', 'held: 1-6 s'),
    'press_and_slide': ('< 0: mu F_n d', '< 0: friction', '+n, 1/sqrt(1+mu^2)', '2-12 s'),
    'contour': ('< 0: mu F_n s', '< 0: friction', '+n (outward), 1/sqrt(1+mu^2)', '2-10 s'),
    'insert': ('< 0', '< 0: rim, walls', '+z; friction against the peg', '4-12 s'),
    'hand_over': ('> 0: the person', '> 0: the teacher yields', 'along the pull', '0.5-3 s'),
    'turn': ('< 0: spindle friction', '< 0: M . w', 'moment against the turn', '1-4 s'),
    'push': ('< 0: mu m g d', '< 0: the box pushes back', 'against the push', '2-10 s'),
}
# The main contact phase of each skill's plan (its phase numbers; None: every contact
# phase): the ramp, the slides, the path, going in and coming out, the turn, the push.
MAIN = {
    'touch': (2,),
    'press': (2, 3),
    'press_and_slide': None,
    'contour': (4,),
    'insert': (3, 4, 6),
    'hand_over': None,
    'turn': (3,),
    'push': (3,),
}


def demonstrate(skill: str, seed: int, k: int) -> Audit:
    d = Demonstration(skill, (seed, SKILLS.index(skill), k), rate_hz=1000.0, lead=0.5, tail=0.3)
    return audit(d)


def direction(a: Audit) -> float:
    """The median over the contact of the force's (moment's, for a turn) component along
    the skill's expected direction, per newton (newton metre) of it: +1 exactly along,
    -1 against."""
    f = a.force
    fn = np.linalg.norm(f, axis=1)
    contact = fn > 1.0
    if a.skill == 'hand_over':
        pull = a.info['R_base'].T @ np.asarray(a.info['pull_dir'])
        return float(np.median((f[contact] @ pull) / fn[contact]))
    if a.skill == 'push':
        u = a.info['R_base'].T @ np.asarray(a.info['push_dir'])
        return float(np.median(-(f[contact] @ u) / fn[contact]))
    if a.skill == 'turn':
        w = np.linalg.norm(a.omega, axis=1)
        m = np.linalg.norm(a.torque, axis=1)
        turning = (w > 0.1) & (m > 0.05)
        cos = np.sum(a.torque[turning] * a.omega[turning], axis=1) / (w[turning] * m[turning])
        return float(np.median(-cos))
    # Pressing: along the environment's outward normal (the contacts' normal forces).
    n = a.normal_force[contact]
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return float(np.median(np.sum(f[contact] * n, axis=1) / fn[contact]))


def row(a: Audit) -> dict:
    contact = np.array([k == 'contact' for k in a.kind])
    phases = MAIN[a.skill]
    if a.skill == 'press_and_slide':  # the slides (and the short holds between them)
        main = contact & (a.phase >= 4)
    else:
        main = contact if phases is None else np.isin(a.phase, phases)
    # In a hand-over the person's hand does the work (a force by script, or the palm's
    # contact); the passivity column takes the environment's alone.
    power = a.environment_power + a.person
    start, end = a.info['contact']
    p0, p1 = a.info['planned_contact']
    return {
        'work': a.work(power),
        'friction': a.work(a.slip),
        'normal': a.work(a.normal),
        'given': float(np.max(np.cumsum(a.environment_power)) * a.dt),
        'power': a.work(power, main) / max(main.sum() * a.dt, 1e-9),
        'slip_max': float(a.slip.max()),
        'slip_gain': a.work(np.maximum(a.slip, 0.0)),
        'linear': float(np.sum(np.einsum('ij,ij->i', a.force, a.velocity)) * a.dt),
        'direction': direction(a),
        'duration': end - start,
        'planned': p1 - p0,
    }


def _range(v, digits: int = 3) -> str:
    v = np.asarray(v)
    return f'{np.median(v):+.{digits}f} ({v.min():+.{digits}f} .. {v.max():+.{digits}f})'


def table(rows: dict[str, list[dict]]) -> str:
    """The two markdown tables: energy, and force and duration."""
    out = [
        '| skill | work, expected | work, simulated [J] | of it friction [J] | of it normal [J] '
        '| most given back [J] | power, expected | mean power, simulated [W] '
        '| largest friction power [W] | friction gained [mJ] | F . v_tcp [J] |',
        '|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for skill, rs in rows.items():
        e = EXPECTED[skill]

        def col(key, digits=3, rs=rs):
            return _range([r[key] for r in rs], digits)

        given = 'active' if skill == 'hand_over' else f'{max(r["given"] for r in rs):+.4f}'
        gain = 1000 * max(r['slip_gain'] for r in rs)
        out.append(
            f'| {skill} | {e[0]} | {col("work")} | {col("friction")} | {col("normal")} '
            f'| {given} | {e[1]} | {col("power")} | {max(r["slip_max"] for r in rs):+.4f} '
            f'| {gain:.2f} | {col("linear")} |'
        )
    out += [
        '',
        '| skill | force, expected | along it, simulated (+1 along, -1 against) '
        '| contact, expected | planned [s] | simulated, first to last touch [s] |',
        '|---|---|---|---|---|---|',
    ]
    for skill, rs in rows.items():
        e = EXPECTED[skill]
        d = [r['duration'] for r in rs]
        pl = [r['planned'] for r in rs]
        out.append(
            f'| {skill} | {e[2]} | {_range([r["direction"] for r in rs], 2)} | {e[3]} '
            f'| {np.median(pl):.2f} ({min(pl):.2f} .. {max(pl):.2f}) '
            f'| {np.median(d):.2f} ({min(d):.2f} .. {max(d):.2f}) |'
        )
    return '\n'.join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--per-skill', type=int, default=5, help='demonstrations per skill (5)')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--skills', nargs='+', default=list(SKILLS))
    args = ap.parse_args(argv)
    t0 = time.process_time()
    rows: dict[str, list[dict]] = {}
    for skill in args.skills:
        rows[skill] = []
        for k in range(args.per_skill):
            a = demonstrate(skill, args.seed, k)
            r = row(a)
            rows[skill].append(r)
            print(
                f'# {skill} {k}: {a.environment} {a.tool}: work {r["work"]:+.4f} J, friction '
                f'{r["friction"]:+.4f} J, direction {r["direction"]:+.2f}',
                file=sys.stderr,
            )
    print(table(rows))
    print(
        f'\nN = {args.per_skill} per skill, seed {args.seed}, {time.process_time() - t0:.0f} s CPU.'
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
