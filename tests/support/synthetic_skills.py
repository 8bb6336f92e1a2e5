"""Synthetic, physically shaped demonstrations of the eight skills (no physics engine).

Used by the recognition tests (small windows made on the fly) and the recognition and
label benchmarks, and as a stand-in dataset when the simulated one (`kroco simulate`) is
missing:

    .venv/bin/python tests/support/synthetic_skills.py -o /tmp/synthetic.h5 --per-skill 50

Each demonstration is a continuous-time profile (approach in free motion, contact,
retreat) sampled at any rate, so the same motion can be sampled at 50 Hz and at 1 kHz.
The base frame is rotated and shifted at random per demonstration. The wrench is what the
environment applies to the robot: friction opposes the motion, a pushed object resists it.
Shapes, per skill during contact:
  touch            brief small force bump normal to a surface, almost no motion
  press            force ramp to a plateau, sub-millimetre compression
  press_and_slide  normal force plus a straight tangential slide with friction
  contour          normal force along a curved path whose normal turns with it
  insert           grasped tool moved along its axis against rising friction, small wobble
  hand_over        a person's hand: small wandering forces, small displacements, gripper open
  turn             rotation about a lever axis against a resisting moment
  push             a loose object pushed straight: force against the motion, no normal load
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'src'))

from kroco_ros.core.geometry import quat_mul, rotvec_to_matrix, rotvec_to_quat
from kroco_ros.core.recognition.dataset import Interaction, write_dataset
from kroco_ros.core.samples import Samples
from kroco_ros.core.skills import SKILLS

ENVIRONMENTS = {'steel_plate': 0.15, 'wood_board': 0.35, 'rubber_mat': 0.6}  # friction mu
TOOLS = {'fingers': 0.02, 'bar': 0.10, 'cylinder': 0.06}  # lever arm [m]


def _smooth_step(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


@dataclass
class Demo:
    """One demonstration as continuous profiles; `sample(rate)` gives Samples."""

    skill: str
    environment: str
    tool: str
    t_approach: float
    t_contact: float
    t_retreat: float
    params: dict
    base_rot: np.ndarray  # rotation vector of the (random) base frame
    base_shift: np.ndarray

    @property
    def duration(self) -> float:
        return self.t_approach + self.t_contact + self.t_retreat

    def sample(
        self, rate_hz: float, rng: np.random.Generator, noise: bool = True, t0: float = 0.0
    ) -> Samples:
        t = np.arange(0.0, self.duration, 1.0 / rate_hz)
        p, rv, f, m, g, h = _profile(self, t)
        if noise:
            bias_f, bias_m = self.params['bias_f'], self.params['bias_m']
            f = f + bias_f + rng.normal(0, 0.06, f.shape)
            m = m + bias_m + rng.normal(0, 0.003, m.shape)
            p = p + rng.normal(0, 2e-5, p.shape)
        R = rotvec_to_matrix(self.base_rot)
        q = quat_mul(rotvec_to_quat(self.base_rot), rotvec_to_quat(rv))
        return Samples(t + t0, p @ R.T + self.base_shift, q, f @ R.T, m @ R.T, g, h.astype(np.int8))


def random_demo(
    skill: str, rng: np.random.Generator, environment: str | None = None, tool: str | None = None
) -> Demo:
    env = environment or str(rng.choice(list(ENVIRONMENTS)))
    tool = tool or (
        'cylinder'
        if skill == 'insert'
        else 'fingers'
        if skill == 'hand_over'
        else str(rng.choice(list(TOOLS)))
    )
    u = rng.uniform
    contact = {
        'touch': u(0.25, 0.7),
        'press': u(1.5, 4.0),
        'press_and_slide': u(2.0, 5.0),
        'contour': u(2.5, 6.0),
        'insert': u(1.5, 4.0),
        'hand_over': u(1.0, 3.0),
        'turn': u(1.5, 4.0),
        'push': u(2.0, 5.0),
    }[skill]
    params = dict(
        mu=ENVIRONMENTS[env],
        arm=TOOLS[tool],
        f_normal=u(3, 8) if skill == 'touch' else u(10, 30) if skill == 'press' else u(6, 20),
        speed=u(0.03, 0.10),
        direction=u(0, 2 * np.pi),
        radius=u(0.08, 0.25),
        turn_angle=u(0.5, 1.6) * rng.choice([-1, 1]),
        moment=u(0.6, 2.0),
        push_force=u(4, 12),
        depth=u(0.02, 0.05),
        wobble=u(0.2, 1.0),
        hand_dirs=rng.normal(size=(4, 3)),
        hand_phase=u(0, 2 * np.pi, 4),
        hand_f=u(4, 10),
        bias_f=rng.normal(0, 0.3, 3),
        bias_m=rng.normal(0, 0.01, 3),
        tilt=rng.normal(0, 0.15, 3),
    )
    return Demo(
        skill,
        env,
        tool,
        u(0.4, 1.0),
        contact,
        u(0.3, 0.8),
        params,
        rng.normal(0, 1.0, 3),
        rng.uniform(-0.5, 0.5, 3) + np.array([0.5, 0.0, 0.3]),
    )


def _profile(d: Demo, t: np.ndarray):
    """Position, rotation vector, force, torque, gripper width, grasp status over t."""
    P = d.params
    n = len(t)
    tc = np.clip(t - d.t_approach, 0.0, d.t_contact)  # time into the contact
    s = tc / d.t_contact  # 0..1 along the contact
    inside = (t >= d.t_approach) & (t <= d.t_approach + d.t_contact)
    ramp = _smooth_step(tc / 0.15) * _smooth_step((d.t_contact - tc) / 0.15)
    ramp = np.where(inside, ramp, 0.0)
    # Approach from above and retreat upwards, in free motion.
    lift = 0.05 * (1 - _smooth_step(t / d.t_approach)) + 0.05 * _smooth_step(
        (t - d.t_approach - d.t_contact) / d.t_retreat
    )
    c, sn = np.cos(P['direction']), np.sin(P['direction'])
    e_t = np.array([c, sn, 0.0])  # tangential direction
    e_n = np.array([0.0, 0.0, 1.0])  # surface normal (up)
    p = np.zeros((n, 3))
    p[:, 2] = lift
    rv = np.tile(P['tilt'], (n, 1))
    f = np.zeros((n, 3))
    m = np.zeros((n, 3))
    g = np.zeros(n)
    h = -np.ones(n)
    sk = d.skill
    if sk in ('touch', 'press'):
        fn = P['f_normal'] * (np.sin(np.pi * s) ** 2 if sk == 'touch' else ramp)
        f = np.outer(fn, e_n)
        p[:, 2] -= fn / 20000.0  # compliance of the surface
    elif sk in ('press_and_slide', 'push'):
        dist = P['speed'] * d.t_contact
        x = dist * _smooth_step(s)
        p += np.outer(x, e_t)
        v = np.gradient(x, t) if n > 1 else np.zeros(n)
        moving = np.tanh(v / 0.005)
        if sk == 'press_and_slide':
            fn = P['f_normal'] * ramp
            f = np.outer(fn, e_n) - np.outer(P['mu'] * fn * moving, e_t)
        else:  # pushed object resists with its sliding friction, no load on the surface
            f = -np.outer(P['push_force'] * ramp * (0.3 + 0.7 * moving), e_t)
    elif sk == 'contour':
        r, ang = P['radius'], P['speed'] * d.t_contact / P['radius'] * _smooth_step(s)
        centre = -r * np.array([c, sn, 0.0])
        radial = np.column_stack(
            (np.cos(ang + P['direction']), np.sin(ang + P['direction']), np.zeros(n))
        )
        tang = np.column_stack((-radial[:, 1], radial[:, 0], np.zeros(n)))
        p += centre + r * radial - centre - r * np.array([c, sn, 0.0])
        fn = P['f_normal'] * ramp
        moving = np.where(inside & (s > 0.02) & (s < 0.98), 1.0, 0.0)
        f = radial * fn[:, None] - tang * (P['mu'] * fn * moving)[:, None]
        rv[:, 2] += ang  # the tool follows the edge
    elif sk == 'insert':
        depth = P['depth'] * _smooth_step(s)
        p[:, 2] -= depth
        fr = (2.0 + 8.0 * s) * ramp  # friction rises with depth
        f = np.outer(fr, e_n)
        wob = P['wobble'] * np.sin(2 * np.pi * 1.5 * tc) * ramp
        m = np.outer(wob, np.array([-sn, c, 0.0]))
        g[:] = 0.6
        h[:] = 1
    elif sk == 'hand_over':
        ph = P['hand_phase']
        fh = np.zeros((n, 3))
        for i in range(4):
            fh += np.outer(np.sin(2 * np.pi * (0.3 + 0.2 * i) * tc + ph[i]), P['hand_dirs'][i])
        fh = P['hand_f'] * ramp[:, None] * (0.5 * fh / 2.0 + np.array([0.0, 0.0, 0.5]))
        f = fh
        p += fh / 1500.0  # the robot yields a little
        m = np.cross(np.array([0.0, 0.0, -P['arm']]), fh)
    elif sk == 'turn':
        ang = P['turn_angle'] * _smooth_step(s)
        rv[:, 2] += ang
        w = np.gradient(ang, t) if n > 1 else np.zeros(n)
        m = np.outer(-P['moment'] * ramp * np.tanh(w / 0.05), e_n)
        rl = 0.03  # small lever offset
        p += rl * np.column_stack((np.cos(ang) - 1, np.sin(ang), np.zeros(n)))
        f = np.outer(
            -0.3 * P['moment'] / rl * ramp * np.tanh(w / 0.05) * 0.05, np.array([0.0, 1.0, 0.0])
        )
        g[:] = 0.5
        h[:] = 1
    if sk not in ('hand_over', 'insert', 'turn'):
        # The wrench acts at the tool tip: a moment arm from the sensor to the tip.
        m = m + np.cross(np.array([0.0, 0.0, -P['arm']]), f)
    if sk in ('press_and_slide', 'contour', 'push', 'touch', 'press') and P['arm'] > 0.05:
        g[:], h[:] = 0.55, 1  # a grasped bar or cylinder
    return p, rv, f, m, g, h


def make_interactions(
    per_skill: int, seed: int = 0, rate_hz: float = 50.0, skills=SKILLS
) -> list[Interaction]:
    rng = np.random.default_rng(seed)
    out = []
    for _i in range(per_skill):
        for skill in skills:
            d = random_demo(skill, rng)
            out.append(
                Interaction(
                    str(len(out)),
                    skill,
                    d.sample(rate_hz, rng),
                    d.tool,
                    d.environment,
                    {'synthetic': 1},
                )
            )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('-o', '--output', required=True)
    ap.add_argument('--per-skill', type=int, default=50)
    ap.add_argument('--seed', type=int, default=0)
    a = ap.parse_args(argv)
    items = make_interactions(a.per_skill, a.seed)
    write_dataset(
        a.output, items, {'source': 'tests/support/synthetic_skills.py (synthetic, no physics)'}
    )
    print(f'{a.output}: {len(items)} synthetic demonstrations')
    return 0


if __name__ == '__main__':
    sys.exit(main())
