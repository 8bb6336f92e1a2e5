"""Simulated kinesthetic teaching, one sample at a time: the API the live driver uses.

A `Demonstration` is one skill demonstrated once, in a fresh PyBullet client, fully
determined by its seed. A `TeachingSession` chains demonstrations into one stream on one
simulated clock and hands out an `Annotation` (the teacher's ground truth) right after
each demonstration's retreat ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from kroco_ros.core.recognition.scoring import Annotation
from kroco_ros.core.skills import skill_id

from ..robot import FINGER_MAX_OPENING, HAND_LINK, JOINT_NAMES, Q_REST, TOOL_LINK, Panda
from ..tools import load_tools
from ..world import new_client, physics_rate
from . import families
from .environments import build, check_plain_shapes
from .grasp import GraspStatus
from .holes import make_hole
from .motion import APPROACH, CONTACT, RETREAT, Tremor
from .parts import HeldPart
from .scenes import Scene, draw, load_scenes
from .sensor import WristLoad
from .style import Style, apply_style, draw_style
from .teacher import PLANNERS

PHYSICS_HZ = 1000.0
# How long before its first contact phase a plan may touch: a guarded approach reaches
# the surface before its end [s].
EARLY_S = 1.0


@dataclass
class Sample:
    t: float  # simulated seconds since the session started
    position: np.ndarray  # (3,) tool centre point, base frame
    orientation: np.ndarray  # (4,) x y z w, base frame
    force: np.ndarray  # (3,) external force on the robot, base frame [N]
    torque: np.ndarray  # (3,) external moment about the wrist sensor point [Nm]
    gripper_width: float  # 0 open .. 1 closed
    grasp_status: int  # -1 no object, 0 moving, 1 holding
    joint_position: np.ndarray
    joint_velocity: np.ndarray
    joint_effort: np.ndarray


class Demonstration:
    """One demonstration of `skill`, reproducible from `seed` (any numpy seed).

    `style` overrides the drawn teaching style (`Style.nominal()`: the plain scripted
    teacher), `families_given` the drawn teaching-style families (dimension -> value,
    sim/teaching/families.py; `families.plain(skill)`: the teacher before families). For
    datasets, `lead` starts the simulation that many seconds before the earliest the plan
    can touch (the free motion before is not stored) and `tail` ends it that long after
    the last contact, once the retreat has begun.
    """

    def __init__(
        self,
        skill: str,
        seed,
        rate_hz: float = 50.0,
        physics_hz: float = PHYSICS_HZ,
        tool: str | None = None,
        environment: str | None = None,
        t0: float = 0.0,
        demo_id: int = 0,
        style: Style | None = None,
        lead: float | None = None,
        tail: float | None = None,
        load: WristLoad | None = None,
        families_given: dict[str, str] | None = None,
    ):
        self.skill = skill_id(skill)
        self.demo_id = demo_id
        self.rate_hz = float(rate_hz)
        self.physics_hz, self.substeps = physics_rate(self.rate_hz, physics_hz)
        rng = np.random.default_rng(seed)
        # The teaching-style families draw from a stream of their own (families.py): a
        # demonstration of default values is the one it was before families existed.
        fam = rng.spawn(1)[0]
        cfg = load_scenes()
        choice = cfg['skills'][self.skill]
        self.env_name, self.families = families.choose(
            self.skill, rng, fam, environment, families_given
        )
        # An environment may accept only some tools (e.g. the bare gripper's soft fingers
        # catch on a box's corner).
        allowed = cfg['environments'][self.env_name].get('tools')
        tools = [t for t in choice['tools'] if allowed is None or t in allowed]
        self.tool_name = tool or str(rng.choice(tools))
        world = cfg['world']
        yaw = draw(rng, world['base_yaw'])
        reach, lateral = draw(rng, world['reach']), draw(rng, world['lateral'])
        # Style and mounting draw from their own stream: the planners' draws stay put.
        extra = np.random.default_rng(rng.integers(2**63))
        self.mounting = _mounting(extra, cfg['mounting'], load_tools()[self.tool_name])
        self.tool = self.mounting.pop('tool')
        if self.tool.held and self.families.get('ending') == 'let_go':
            # A part the teacher lets go is a body of its own in the fingers, not a link
            # of the robot's model (sim/teaching/parts.py).
            self.tool = replace(self.tool, loose=True)
        centre = np.array(
            [
                reach * math.cos(yaw) - lateral * math.sin(yaw),
                reach * math.sin(yaw) + lateral * math.cos(yaw),
                0.0,
            ]
        )
        self.client = c = new_client(self.physics_hz)
        open_start = self.skill in _OPEN_START and not self.tool.held
        opening0 = FINGER_MAX_OPENING if open_start else self.tool.grip_opening
        robot, env = build(
            c,
            lambda: Panda(
                c,
                self.tool,
                yaw,
                Q_REST,
                self.physics_hz,
                opening0,
                self.mounting['base_height'],
                self.mounting['sensor_offset'],
            ),
            self.env_name,
            rng,
            centre,
        )
        if env.kind == 'hole':
            make_hole(c, env, self.tool, yaw)
        check_plain_shapes(c)  # the sensor's friction sign needs them (environments.py)
        self.robot = robot
        self.scene = Scene(c, robot, self.tool, env, self.physics_hz, yaw, dict(self.families), fam)
        self.plan = PLANNERS[self.skill](self.scene, rng)
        for dim, value in self.families.items():  # the plan may say it did otherwise
            self.plan.info.setdefault(families.PREFIX + dim, value)
        self.style = draw_style(extra, self.skill, self.plan) if style is None else style
        apply_style(self.plan, self.style)
        self.plan.tremor = Tremor(rng, scale=self.style.tremor)
        # Start late (datasets): `lead` s before the plan can first touch, which is in its
        # last approach phase, at most EARLY_S before its first contact phase.
        self.t_start = 0.0
        if lead is not None:
            kinds = [p.kind for p in self.plan.phases]
            last = max((i for i, k in enumerate(kinds) if k == APPROACH), default=0)
            contact = kinds.index(CONTACT) if CONTACT in kinds else last
            earliest = max(self.plan.phase_start(last), self.plan.phase_start(contact) - EARLY_S)
            # Before its start (and after its end) the plan holds its first (last) pose:
            # a fast teacher's short approach still gets its free motion.
            self.t_start = earliest - float(lead)
        self.tail = tail
        first = self.plan.target(self.t_start)
        robot.reset_pose(first.position, first.orientation, first.velocity, first.angular_velocity)
        self.part: HeldPart | None = None
        if self.tool.loose:
            # Let go from the plan's release phase on, once no finger touches it.
            release, plan = int(self.plan.info['release_phase']), self.plan
            self.part = HeldPart(c, robot, self.tool, lambda t: plan.phase_at(t)[0] >= release)
            self.part.place()
        s = cfg['sensor']
        # The sensor's bias, in its own (the hand's) frame, and its white noise.
        self.force_bias = rng.normal(0.0, s['force_bias'], 3)
        self.torque_bias = rng.normal(0.0, s['torque_bias'], 3)
        self.force_noise, self.torque_noise = float(s['force_noise']), float(s['torque_noise'])
        self.noise = np.random.default_rng(rng.integers(2**63))
        # What a real sensor feels besides contacts (sim/teaching/sensor.py); None: contacts only.
        self.load = load
        self._load_rng = None if load is None else load.rng(demo_id)
        self.t0 = float(t0)
        self.k = 0  # samples taken
        self.n_samples = int(
            math.ceil((self.plan.duration - self.t_start + (tail or 0.0)) * self.rate_hz)
        )
        self.contact_start: float | None = None
        self.contact_end: float | None = None
        self._grasp = GraspStatus(robot.opening_cmd, self.tool.held)

    @property
    def finished(self) -> bool:
        if self.k >= self.n_samples:
            return True
        if self.tail is None or self.contact_end is None:
            return False
        t = self.t_start + self.k / self.rate_hz
        if t - (self.contact_end - self.t0) < self.tail:
            return False
        return self.plan.phases[self.plan.phase_at(t)[0]].kind == RETREAT

    def annotation(self) -> Annotation:
        start = self.contact_start if self.contact_start is not None else self.t0
        end = self.contact_end if self.contact_end is not None else start
        return Annotation(self.demo_id, self.skill, start, end, self.tool_name, self.env_name)

    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    def _external(self, t: float) -> list[tuple[np.ndarray, np.ndarray]]:
        r = self.robot
        return [(f, r.tcp_pos_w if p is None else p) for f, p in self.plan.external_at(t)]

    def step(self) -> Sample:
        """Advance one sample period and return the sample at its end."""
        r, c = self.robot, self.client
        dt = 1.0 / self.physics_hz
        base = self.k * self.substeps
        link = TOOL_LINK if r.has_tool_link else HAND_LINK
        coupling = self.plan.coupling
        part = self.part
        # Looked up once: the client's wrapper builds a new callable on every lookup.
        target, push, step = self.plan.target, c.applyExternalForce, c.stepSimulation
        for i in range(self.substeps):
            t = self.t_start + (base + i) * dt
            if coupling is not None:
                coupling.set(t)
            if part is not None:
                part.update(t)
                r.payload = part.payload_base()  # the controller carries a held part
            r.control(r.target_to_base(target(t)))
            for f, p in self._external(t):
                push(r.id, link, f.tolist(), p.tolist(), 1)  # WORLD_FRAME
            step()
            r.update_state()
        self.k += 1
        t_local = self.t_start + self.k / self.rate_hz
        t = self.t0 + t_local
        ext = self._external(min(t_local, self.plan.duration))
        f, m, touching = r.contact_wrench(ext, None if part is None else part.excluded())
        if part is not None and part.held:
            # Touching the environment through the part; its weight compensated, as a
            # configured payload's, unless the sensor is to carry every weight (load).
            touching = touching or part.touching()
            if self.load is None or not self.load.weight:
                w, mw = part.compensation_w(r.sensor_pos_w)
                f, m = f - r.to_base(w), m - r.to_base(mw)
        if coupling is not None:
            m = m + r.to_base(coupling.moment_w())
        if touching or any(np.linalg.norm(e[0]) > 0 for e in ext):
            if self.contact_start is None:
                self.contact_start = t
            self.contact_end = t
        # The bias is fixed to the sensor (a strain gauge's offset, like WristLoad's): it
        # turns with the hand, so in the base frame it changes with the pose.
        R = r.R_base.T @ r.hand_R_w  # the sensor's (the hand's) axes in the base frame
        f = f + R @ self.force_bias + self.noise.normal(0.0, self.force_noise, 3)
        m = m + R @ self.torque_bias + self.noise.normal(0.0, self.torque_noise, 3)
        if self.load is not None and self._load_rng is not None:  # (both or neither)
            lf, lm = self.load.wrench(r, self._load_rng)
            f, m = f + lf, m + lm
        opening = r.opening
        return Sample(
            t,
            r.tcp_pos.copy(),
            r.tcp_orn.copy(),
            f,
            m,
            float(min(max(1.0 - opening / FINGER_MAX_OPENING, 0.0), 1.0)),
            self._grasp.update(r, self.tool.held and (self.part is None or self.part.held)),
            r.q.copy(),
            r.qd.copy(),
            r.joint_efforts(),
        )


def _mounting(rng: np.random.Generator, spec: dict, tool) -> dict:
    """The robot's base height, the sensor's mounting and where the tool is grasped."""
    out = {
        'base_height': draw(rng, spec['base_height']),
        'sensor_offset': draw(rng, spec['sensor_offset']),
        'tool': tool,
    }
    if tool.held:
        # The teacher puts the tool in the fingers a little higher or lower: the tool
        # centre point (and every moment's lever arm) moves with it. Whole millimetres,
        # so few robot models are built.
        shift = round(draw(rng, spec['grasp_shift']), 3)
        out['tool'] = replace(tool, top=tool.top + shift, tcp_offset=tool.tcp_offset + shift)
    out['tcp_offset'] = out['tool'].tcp_offset
    return out


# Skills demonstrated with the gripper open from the start.
_OPEN_START = {'push', 'turn'}


class TeachingSession:
    """Scripted kinesthetic teaching of `skills`, streamed sample by sample.

    Demonstration k shows skills[k % len(skills)]; with `repeat` the list starts over
    forever, otherwise the session is `done` after `per_skill` rounds.
    """

    def __init__(
        self,
        skills=('touch', 'press', 'press_and_slide'),
        rate_hz: float = 250.0,
        seed: int = 0,
        repeat: bool = False,
        per_skill: int = 1,
        physics_hz: float = PHYSICS_HZ,
        load: WristLoad | None = None,
    ):
        self.skills = [skill_id(s) for s in skills]  # UnknownSkillError names the valid ones
        if not self.skills:
            raise ValueError('a teaching session needs at least one skill')
        if not 50.0 <= rate_hz <= 1000.0:
            raise ValueError(f'rate_hz must be within 50 and 1000 Hz, got {rate_hz}')
        self.rate_hz = float(rate_hz)
        self.physics_hz = physics_hz
        self.load = load  # what the wrist sensor feels besides contacts; None: contacts only
        self.seed = int(seed)
        self.repeat = bool(repeat)
        self.per_skill = int(per_skill)
        self.joint_names = list(JOINT_NAMES)
        self.n_demos = None if self.repeat else self.per_skill * len(self.skills)
        self._k = 0  # samples taken in the session
        self._demo_id = 0
        self._demo: Demonstration | None = None
        self.done = False
        self._start_demo()

    def _start_demo(self) -> None:
        skill = self.skills[self._demo_id % len(self.skills)]
        self._demo = Demonstration(
            skill,
            (self.seed, self._demo_id),
            self.rate_hz,
            self.physics_hz,
            t0=self._k / self.rate_hz,
            demo_id=self._demo_id,
            load=self.load,
        )

    def step(self) -> tuple[Sample, Annotation | None]:
        if self.done:
            raise RuntimeError('the teaching session is done')
        d = self._demo
        assert d is not None  # one runs until the session is done
        sample = d.step()
        self._k += 1
        sample.t = self._k / self.rate_hz
        annotation = None
        if d.finished:
            annotation = d.annotation()
            d.close()
            self._demo_id += 1
            if self.n_demos is not None and self._demo_id >= self.n_demos:
                self.done = True
                self._demo = None
            else:
                self._start_demo()
        return sample, annotation

    def close(self) -> None:
        if self._demo is not None:
            self._demo.close()
            self._demo = None
        self.done = True

    def __enter__(self) -> TeachingSession:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
