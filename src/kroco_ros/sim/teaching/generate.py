"""Simulated datasets in the KROCO layout (paper Sec. V-A): one labelled demonstration per
entry, logged at 50 Hz, approach - contact - retreat, trimmed to a little free motion
around the contact.

Demonstration k of a skill depends only on (seed, skill, k): the same entry comes out
whatever the other skills asked for, the number of worker processes or their order.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace

import numpy as np

from kroco_ros.core.recognition.dataset import Interaction
from kroco_ros.core.samples import KROCO_RATE_HZ, SAMPLE_FIELDS, Samples, resample
from kroco_ros.core.skills import SKILLS, skill_id

from . import families
from .session import PHYSICS_HZ, Demonstration

DEFAULT_PER_SKILL = 100  # issue 8: at least 100 demonstrations per skill
#: Free motion kept before and after the contact [s], drawn per demonstration.
MARGIN_S = (0.5, 1.0)
#: Free motion simulated beyond the stored margin: the arm starts at the teacher's pose
#: and velocity, this leaves it time to settle into tracking [s].
SETTLE_S = 0.4


@dataclass(frozen=True)
class DemoSpec:
    index: int  # position in the dataset
    skill: str
    k: int  # the k-th demonstration of this skill
    seed: int
    attempt: int = 0  # a demonstration that never made contact is tried again

    @property
    def demo_seed(self) -> tuple[int, ...]:
        base = (self.seed, SKILLS.index(self.skill), self.k)
        return base if self.attempt == 0 else (*base, self.attempt)


#: How often a demonstration that never made contact is drawn again: a person whose
#: touch missed the surface (a fast, light teacher with a tilted tool can) tries again.
ATTEMPTS = 5


def demo_specs(skills: Iterable[str], per_skill: int, seed: int) -> list[DemoSpec]:
    """Skills interleaved (touch, press, ..., touch, press, ...)."""
    skills = [skill_id(s) for s in skills]
    out: list[DemoSpec] = []
    for k in range(per_skill):
        for s in skills:
            out.append(DemoSpec(len(out), s, k, seed))
    return out


def simulate_one(
    spec: DemoSpec,
    physics_hz: float = PHYSICS_HZ,
    rate_hz: float = KROCO_RATE_HZ,
    stream: bool = False,
):
    """One demonstration, sensed at `rate_hz`, trimmed around its contact and brought to
    KROCO's 50 Hz (box-filtered when sensed faster). With `stream`, also the whole
    untrimmed stream at `rate_hz` (a dict of arrays) and its annotation.

    Only what is stored is simulated (plus SETTLE_S): the free motion long before and
    after the contact is skipped, unless `stream` asks for all of it. A demonstration
    that touched earlier than its plan said is simulated again from its beginning."""
    for attempt in range(ATTEMPTS):
        spec = replace(spec, attempt=attempt)
        rng = np.random.default_rng((*spec.demo_seed, 1))
        margin = rng.uniform(*MARGIN_S, 2)
        samples, ann, info = _run(spec, physics_hz, rate_hz, None if stream else margin)
        t = np.array([s.t for s in samples])
        if not stream and (
            t[0] > ann.start - margin[0] - 1e-9 or t[-1] < ann.end + margin[1] - 1e-9
        ):
            # The contact began earlier (or ended later) than the plan's phases said: the
            # whole demonstration, then (as deterministic as the short one).
            samples, ann, info = _run(spec, physics_hz, rate_hz, None)
            t = np.array([s.t for s in samples])
        if ann.end > ann.start:
            break
    else:
        raise RuntimeError(
            f'{spec.skill} demonstration {spec.k}: no contact in {ATTEMPTS} attempts'
        )
    if attempt:
        info['attempt'] = attempt
    full = None
    if stream:
        full = {
            f: np.array([getattr(s, f) for s in samples])
            for f in (*SAMPLE_FIELDS, 'joint_position', 'joint_velocity', 'joint_effort')
        }
        full['annotation'] = ann
    lo = ann.start - margin[0]
    hi = ann.end + margin[1]
    keep = (t >= lo - 1e-9) & (t <= hi + 1e-9)
    idx = np.flatnonzero(keep)
    sel = [samples[i] for i in idx]
    t0 = sel[0].t
    out = Samples(
        np.array([s.t - t0 for s in sel]),
        np.array([s.position for s in sel]),
        np.array([s.orientation for s in sel]),
        np.array([s.force for s in sel]),
        np.array([s.torque for s in sel]),
        np.array([s.gripper_width for s in sel]),
        np.array([s.grasp_status for s in sel], dtype=np.int8),
    )
    if rate_hz != KROCO_RATE_HZ:
        out = resample(out, KROCO_RATE_HZ)
    attrs = {
        'seed': spec.seed,
        'demo': spec.k,
        'contact_start': ann.start - t0,
        'contact_end': ann.end - t0,
        **info,
    }
    it = Interaction(str(spec.index), spec.skill, out, ann.tool, ann.environment, attrs)
    return (it, full) if stream else it


def _run(spec: DemoSpec, physics_hz: float, rate_hz: float, margin):
    """Samples, annotation and attributes of one demonstration; with `margin` (before,
    after) simulated only from a little before the last approach phase to a little after
    the last contact."""
    lead = tail = None
    if margin is not None:
        lead, tail = margin[0] + SETTLE_S, margin[1] + 0.05
    d = Demonstration(
        spec.skill,
        spec.demo_seed,
        rate_hz=rate_hz,
        physics_hz=physics_hz,
        demo_id=spec.index,
        lead=lead,
        tail=tail,
    )
    try:
        samples = []
        while not d.finished:
            samples.append(d.step())
        ann = d.annotation()
        info = {'base_yaw': d.scene.base_yaw, 'physics_hz': d.physics_hz, **_env_attrs(d)}
    finally:
        d.close()
    return samples, ann, info


def _env_attrs(d: Demonstration) -> dict:
    out: dict[str, float | str] = {}
    for k in ('friction', 'friction_torque', 'mass', 'stiffness', 'radius'):
        if k in d.scene.env.params:
            out[k] = float(d.scene.env.params[k])
    if 'force' in d.plan.info:
        out['target_force'] = float(d.plan.info['force'])
    if 'path_shape' in d.plan.info:
        out['path'] = str(d.plan.info['path_shape'])
    # The teaching-style families, the teaching style and the mounting (docs/simulation.md).
    out.update(families.attrs(d.plan.info))
    out.update(d.style.attrs())
    m = d.mounting
    out.update(
        base_height=m['base_height'], sensor_offset=m['sensor_offset'], tcp_offset=m['tcp_offset']
    )
    return out


def _worker(args: tuple[DemoSpec, float, float, bool]):
    return simulate_one(*args)


def generate(
    skills: Iterable[str] = SKILLS,
    per_skill: int = DEFAULT_PER_SKILL,
    seed: int = 0,
    jobs: int | None = None,
    physics_hz: float = PHYSICS_HZ,
    progress: Callable[[int], None] | None = None,
    rate_hz: float = KROCO_RATE_HZ,
    on_stream: Callable[[Interaction, dict], None] | None = None,
) -> list[Interaction]:
    """All demonstrations, in dataset order. `progress(n)` is called as each finishes;
    `on_stream(interaction, stream)`, if given, gets each one's whole stream, in order."""
    specs = demo_specs(skills, per_skill, seed)
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(specs)))
    work = [(s, physics_hz, rate_hz, on_stream is not None) for s in specs]
    out = []

    def take(result) -> None:
        it = result[0] if on_stream is not None else result  # else no stream came back
        out.append(it)
        if on_stream is not None:
            on_stream(it, result[1])
        if progress:
            progress(1)

    if jobs == 1:
        for w in work:
            take(_worker(w))
        return out
    # Each worker process makes its own PyBullet clients; imap keeps the order. Forked from a
    # fresh server process, not from this one: a fork of a process with threads (an rclpy
    # executor, a test run's leftovers) can copy a held lock into the child and hang it
    # (a CI run's `--jobs 2` did, for 600 s).
    with multiprocessing.get_context('forkserver').Pool(jobs) as pool:
        for result in pool.imap(_worker, work, chunksize=1):
            take(result)
    return out
