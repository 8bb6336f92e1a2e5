"""The success criteria of bench_execute.py for insert, contour, turn and hand-over, from
the simulator's ground truth (the moved object's pose, the valve's joint, the person's
pull): the benchmark's, never the executor's. The same criterion judges the executed
program and the baseline (the taught poses replayed in position control).

- insert: the peg's tip inside the moved hole (its axis within the hole's half width)
  and as deep below the hole's top as the taught depth, within 3 mm, at some sample;
- contour: over the skill (the executor: its skill phase; the baseline: the taught
  contact's time span), the cylinder's side within 3 mm of the box's side (the distance
  of its axis from the box's rounded outline, minus its radius) on 98 % of the samples,
  and the path gone along it at least 90 % of the taught path's length;
- turn: the valve's joint turned by the taught angle within 10 %, from the start of the
  turn (the executor: its skill phase; the baseline: the teacher's turn) to the end;
- hand-over: with a pull (along the taught pull direction) above the taught threshold,
  the fingers opened at most 0.5 s after the pull reached it (and not before); without
  one (nobody, or a pull at half the threshold), the fingers never opened.
"""

from __future__ import annotations

import numpy as np

from kroco_ros.core.geometry import axis_angle_quat, quat_to_matrix, rotate
from kroco_ros.sim.teaching.execute import RATE_HZ
from kroco_ros.sim.teaching.execute_plans import HANDOVER_MEET_S, TURN_START_S, Person

R_TOOL = 0.0125  # the cylinder's radius
FLOOR = 0.01  # the hole's floor (holes.py)


def _skill_span(run) -> tuple[float, float] | None:
    """The executor's skill phase, from its controller's trace."""
    if run.runner is None:
        return None
    for res in run.runner.results:
        c = res.controller
        if c is None:
            continue
        ts = [t for t, p, _, _ in c.trace if p == 'skill']
        return (ts[0], ts[-1]) if ts else None
    return None


def _taught_span(samples) -> tuple[float, float]:
    f = samples.force - samples.force[:25].mean(axis=0)
    on = np.flatnonzero(np.linalg.norm(f, axis=1) > 1.5)
    return (float(samples.t[on[0]]), float(samples.t[on[-1]])) if len(on) else (0.0, 0.0)


def insert_ok(inst, run) -> bool:
    pos, _ = run.poses['hole']
    top = float(pos[2]) - FLOOR / 2 + float(run.params['top'])
    lateral = np.linalg.norm(run.position[:, :2] - pos[:2], axis=1)
    inside = lateral < float(run.params['half_width'])
    if not inside.any():
        return False
    deepest = float(np.max(top - run.position[inside, 2]))
    return deepest >= inst.distance - 0.003


def _box_gap(run, p: np.ndarray) -> np.ndarray:
    """Each point's distance from the box's side (rounded outline), minus the tool's radius."""
    c, q = run.poses['box']
    sx, sy, _ = (float(v) for v in run.params['size'])
    r = float(run.params['corner_radius'])
    R = quat_to_matrix(q)
    local = (p - c) @ R  # the box's frame
    d = np.abs(local[:, :2]) - [sx / 2 - r, sy / 2 - r]
    outside = np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(np.max(d, axis=1), 0.0)
    return outside - r - R_TOOL


def contour_ok(inst, run, span) -> bool:
    if span is None:
        return False
    on = (run.t >= span[0]) & (run.t <= span[1])
    if on.sum() < 10:
        return False
    p = run.position[on]
    gap = _box_gap(run, p)
    gone = float(np.sum(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)))
    taught = float(np.sum(np.linalg.norm(np.diff(inst.path, axis=0), axis=1)))
    return float(np.mean(np.abs(gap) <= 0.003)) >= 0.98 and gone >= 0.9 * taught


def turn_ok(inst, run, t_start: float) -> bool:
    if not run.joint.size:
        return False
    k = min(int(np.searchsorted(run.t, t_start)), len(run.joint) - 1)
    turned = float(run.joint[-1] - run.joint[k])
    want = float(inst.angle) * float(np.sign(inst.rotation_axis[2]))
    return abs(turned - want) <= 0.1 * abs(want)


def hand_over_ok(person: Person, pulls: bool) -> bool:
    if not pulls:
        return person.released is None
    if person.crossed is None or person.released is None:
        return False
    return 0.0 <= person.released - person.crossed <= 0.5


def person_for(k: int, inst) -> tuple[Person, bool]:
    """Scene k's person: two in three pull (the taught pull direction turned by up to 30
    degrees, 1.3..2 x the threshold, rising over 0.1..0.4 s, 0.5..2.5 s after the robot
    is ready); the third does not (nobody, or a pull at half the threshold)."""
    rng = np.random.default_rng(70_000 + k)
    d = np.asarray(inst.motion_direction, dtype=float)
    axis = np.cross(d, rng.normal(size=3))
    axis /= np.linalg.norm(axis)
    d2 = rotate(axis_angle_quat(axis, float(np.radians(rng.uniform(0, 30)))), d)
    thr = float(inst.threshold)
    force = float(rng.uniform(1.3, 2.0)) * thr
    rise, delay = float(rng.uniform(0.1, 0.4)), float(rng.uniform(0.5, 2.5))
    pulls = k % 3 != 2
    if not pulls:
        force = 0.0 if (k // 3) % 2 else 0.5 * thr
    return Person(d2, force, rise, None, delay, thr, d), pulls


def replay_person(p: Person) -> Person:
    """The same person for the replay: ready when the taught pose was reached."""
    return Person(
        p.direction, p.force, p.rise, HANDOVER_MEET_S + p.delay, 0.0, p.threshold, p.along
    )


def judge(skill, inst, run, samples, person=None, pulls=True, replayed=False) -> bool:
    if skill == 'insert':
        return insert_ok(inst, run)
    if skill == 'contour':
        span = _taught_span(samples) if replayed else _skill_span(run)
        return contour_ok(inst, run, span)
    if skill == 'turn':
        span = None if replayed else _skill_span(run)
        t0 = TURN_START_S if replayed else (span[0] if span else float('inf'))
        return turn_ok(inst, run, t0)
    if skill == 'hand_over':
        return hand_over_ok(person, pulls)
    raise ValueError(skill)


__all__ = ['RATE_HZ', 'judge', 'person_for', 'replay_person']
