"""Teaching styles: how a person demonstrates a skill (issue 8, item 1).

A style is drawn per demonstration from `styles` in sim/scenes.yaml and laid over the
teacher's plan without changing its path: the pace (a time warp of the whole plan, the
guarded moves into contact warped less, since people slow down before they touch), how
long the hand dwells in contact, how hard it presses (a scale on every force the plan
asks for, the person's pull in hand-over too), hesitation (a slowed stretch or a pause)
and the hand's tremor. Finger motions are never hurried: the gripper's speed limit sets
how long closing on a handle takes, and nothing else happens meanwhile.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .motion import CONTACT, Plan, TimeWarp
from .scenes import load_scenes

WARP_STEP = 1e-3  # [s] of plan time per entry of the warp's table


@dataclass(frozen=True)
class Style:
    speed: float  # pace factor: 1 nominal, 2 twice as fast
    force_scale: float  # how hard: planned forces times this (never below the floor)
    dwell: float  # how long: holds in contact last this many times the planned time
    tremor: float  # the hand's tremor amplitude, times the nominal
    hesitation: str  # 'none', 'pause' or 'slow'
    hesitation_at: float  # where, as a fraction of the chosen phase
    hesitation_depth: float  # pause: seconds standing still; slow: the slowed rate
    hesitation_width: float  # plan seconds of the slowed stretch (or of the pause's dip)
    hesitation_phase: int  # index of the phase hesitated in (-1: none)

    @classmethod
    def nominal(cls) -> Style:
        """The scripted teacher unchanged (as before styles existed)."""
        return cls(1.0, 1.0, 1.0, 1.0, 'none', 0.0, 0.0, 0.0, -1)

    def attrs(self) -> dict:
        """The style attributes stored with a dataset entry (docs/simulation.md)."""
        return {
            'speed': self.speed,
            'force_scale': self.force_scale,
            'dwell': self.dwell,
            'tremor_scale': self.tremor,
            'hesitation': self.hesitation,
        }


def _range(rng: np.random.Generator, spec) -> float:
    lo, hi = (float(v) for v in spec)
    return lo if lo == hi else float(rng.uniform(lo, hi))


def draw_style(rng: np.random.Generator, skill: str, plan: Plan) -> Style:
    """A teacher's style for one demonstration of `skill` with `plan`."""
    cfg = load_scenes()['styles']
    per = cfg['skills'][skill]
    lo, hi = cfg['speed']
    speed = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))  # as many slow as fast
    force = _range(rng, per['force'])
    dwell = _range(rng, per['dwell'])
    tremor = _range(rng, cfg['tremor'])
    h = cfg['hesitation']
    kind, at, depth, width, phase = 'none', 0.0, 0.0, 0.0, -1
    if rng.random() < float(h['probability']):
        kind = 'pause' if rng.random() < 0.5 else 'slow'
        in_contact = kind in per.get('hesitate_in_contact', ('pause', 'slow'))
        phases = [
            i
            for i, p in enumerate(plan.phases)
            if p.duration >= 0.3
            and not p.guarded
            and not _fingers_move(plan, i)
            and (in_contact or p.kind != CONTACT)
        ]
        if phases:
            w = np.array([plan.phases[i].duration for i in phases])
            phase = int(rng.choice(phases, p=w / w.sum()))
            at = _range(rng, (0.2, 0.8))
            if kind == 'pause':
                depth, width = _range(rng, h['pause']), 0.1
            else:
                depth, width = _range(rng, h['slow']), _range(rng, h['slow_for'])
        else:
            kind = 'none'
    return Style(speed, force, dwell, tremor, kind, at, depth, width, phase)


def _fingers_move(plan: Plan, i: int) -> bool:
    """Whether the fingers are commanded to a new opening in phase i."""
    opening = plan.phases[i].target(0.0).opening
    if opening is None:
        return False
    if i == 0:
        return True
    p = plan.phases[i - 1]
    return p.target(p.duration).opening != opening


def apply_style(plan: Plan, style: Style) -> None:
    """Lay `style` over `plan`: its time warp and force scale (in place)."""
    cfg = load_scenes()['styles']
    floor = float(cfg['force_floor'])
    if style.force_scale != 1.0:
        s = style.force_scale

        def force(f: float) -> float:
            # A contact lighter than the floor would not reach the segmenter's threshold.
            return max(f * s, min(f, floor))

        plan.force = force
        if 'force' in plan.info:
            plan.info['force'] = force(float(plan.info['force']))
    if style == Style.nominal():
        return
    guarded = style.speed ** float(cfg['guarded_speed_exponent'])
    a_max = float(cfg['max_acceleration'])
    factors = []
    for i, p in enumerate(plan.phases):
        if p.still and p.kind == CONTACT:
            f = 1.0 / style.dwell
        elif p.guarded:
            f = guarded
        else:
            f = style.speed
            # Hurried only as far as a hand can accelerate the arm: the impedance lags by
            # m a / k, and a fast approach must not overshoot into the surface.
            a = _peak_acceleration(p)
            if f > 1.0 and a > 0.0:
                f = max(1.0, min(f, float(np.sqrt(a_max / a))))
        if _fingers_move(plan, i):
            # The gripper's speed limit sets how long closing takes; longer would leave
            # the hand holding still with nothing to feel.
            f = 1.0
        factors.append(f)
    plan.warp = time_warp(plan.ends, np.array(factors), style)


def _peak_acceleration(phase, n: int = 40) -> float:
    """The largest acceleration of a phase's target as planned [m/s^2]."""
    if phase.still or phase.duration <= 0.0:
        return 0.0
    t = np.linspace(0.0, phase.duration, n)
    v = np.array([phase.target(x).velocity for x in t])
    return float(np.linalg.norm(np.diff(v, axis=0), axis=1).max() / (t[1] - t[0]))


def time_warp(ends: np.ndarray, factors: np.ndarray, style: Style) -> TimeWarp:
    """The warp of a plan with phases ending at `ends` (plan time), phase i run at
    `factors[i]` times its planned pace, with the style's hesitation."""
    total = float(ends[-1])
    n = max(2, int(np.ceil(total / WARP_STEP)) + 1)
    tau = np.linspace(0.0, total, n)
    idx = np.minimum(np.searchsorted(ends, tau, side='right'), len(ends) - 1)
    rate = factors[idx].astype(float)
    pause_at = None
    if style.hesitation != 'none' and style.hesitation_phase >= 0:
        i = style.hesitation_phase
        start = float(ends[i - 1]) if i > 0 else 0.0
        centre = start + style.hesitation_at * (float(ends[i]) - start)
        half = style.hesitation_width / 2
        # The hand slows smoothly (a raised-cosine dip of the pace), so the target's
        # velocity never jumps; a pause stands still at the bottom of a short dip.
        low = 0.2 if style.hesitation == 'pause' else style.hesitation_depth
        x = np.clip((tau - centre) / half, -1.0, 1.0)
        rate *= 1.0 - (1.0 - low) * (1.0 + np.cos(np.pi * x)) / 2
        if style.hesitation == 'pause':
            pause_at = centre
    dt = np.diff(tau) * 2.0 / (rate[:-1] + rate[1:])
    t = np.concatenate([[0.0], np.cumsum(dt)])
    if pause_at is not None:
        j = int(np.searchsorted(tau, pause_at))
        t = np.concatenate(
            [t[:j], [t[j - 1] + style.hesitation_depth], t[j:] + style.hesitation_depth]
        )
        tau = np.concatenate([tau[:j], [tau[j - 1]], tau[j:]])
        rate = np.concatenate([rate[:j], [rate[j - 1]], rate[j:]])
    return TimeWarp(t, tau, rate)
