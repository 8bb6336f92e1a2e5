"""Executing task programs in the simulator (docs/execution.md): the commanded scene
(commanded.py, the driver's `teacher:=none`) driven in process by the executor
(core/execution), on a scene changed from where it was taught: the object moved (up to
5 cm, turned and tilted up to 15 degrees about the work point), other friction and
stiffness.

Also a teacher for the benchmark and the tests: a position-controlled demonstration of a
skill through the same commands (`teach`, which knows the scene: it is the person), and
the baseline, the taught trajectory replayed in position control (`replay`).

The executor sees only `Measured` (the sample's pose and wrench, bias and noise in it);
what the scene did (where the object went) is read here for the success criteria.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from kroco_ros.core.commanding import CommandLimits, CommandMailbox
from kroco_ros.core.execution import Command, ExecutionLimits, Measured, Program, ProgramRunner
from kroco_ros.core.execution.program import program_from_session
from kroco_ros.core.geometry import axis_angle_quat, quat_mul, rotate, slerp
from kroco_ros.core.instances import SkillInstance, extract
from kroco_ros.core.samples import Samples

from . import execute_plans as plans
from .commanded import CommandedSession

RATE_HZ = 250.0
K_LIN = 1500.0  # the commanded arm's spring [N/m] (robot.py Gains)


@dataclass(frozen=True)
class SceneChange:
    """How the scene differs from where the program was taught."""

    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m]
    yaw_deg: float = 0.0  # about the vertical through the work point
    tilt_deg: float = 0.0  # about the table's x axis through the work point
    friction: float | None = None  # every environment body's lateral friction
    stiffness: float | None = None  # every environment body's contact stiffness [N/m]

    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        max_m: float = 0.05,
        max_deg: float = 15.0,
        tilt: bool = False,
        vertical: bool = True,
    ) -> SceneChange:
        """Moved by up to `max_m` (a point in a ball; in a disc without `vertical`, for
        objects resting on the table) and turned by up to `max_deg`."""
        d = rng.normal(size=3) * [1.0, 1.0, 1.0 if vertical else 0.0]
        d *= max_m * rng.uniform() ** (1 / 3) / np.linalg.norm(d)
        yaw = float(rng.uniform(-max_deg, max_deg))
        return cls(tuple(float(v) for v in d), yaw, yaw if tilt else 0.0)  # type: ignore[arg-type]

    def describe(self) -> str:
        dx, dy, dz = (v * 100 for v in self.offset)
        out = f'moved ({dx:+.1f}, {dy:+.1f}, {dz:+.1f}) cm, yaw {self.yaw_deg:+.1f} deg'
        if self.tilt_deg:
            out += f', tilt {self.tilt_deg:+.1f} deg'
        if self.friction is not None:
            out += f', friction {self.friction:.2f}'
        if self.stiffness is not None:
            out += f', stiffness {self.stiffness:.0f} N/m'
        return out


def change_scene(session: CommandedSession, change: SceneChange) -> None:
    """Move, turn and re-material every body of the environment (the robot stays)."""
    c, env = session.client, session.env
    centre = env.centre
    q = quat_mul(
        axis_angle_quat(np.array([1.0, 0.0, 0.0]), np.radians(change.tilt_deg)),
        axis_angle_quat(np.array([0.0, 0.0, 1.0]), np.radians(change.yaw_deg)),
    )
    for body in env.bodies.values():
        p, o = c.getBasePositionAndOrientation(body)
        p2 = centre + rotate(q, np.asarray(p) - centre) + np.asarray(change.offset)
        c.resetBasePositionAndOrientation(body, p2.tolist(), quat_mul(q, o).tolist())
        if change.friction is not None:
            c.changeDynamics(body, -1, lateralFriction=float(change.friction))
        if change.stiffness is not None:
            k = float(change.stiffness)
            c.changeDynamics(body, -1, contactStiffness=k, contactDamping=0.02 * k)


@dataclass
class Run:
    """What one simulated run did: the samples, and where the environment's bodies went."""

    t: np.ndarray
    position: np.ndarray
    force: np.ndarray  # measured (bias and noise in it)
    runner: ProgramRunner | None = None
    moved: dict[str, np.ndarray] = field(default_factory=dict)  # body -> displacement [m]
    samples: Samples | None = None
    # Ground truth for the success criteria (never the executor's): each environment
    # body's pose at the end (position, orientation x y z w), the environment's
    # parameters, each sample's joint angles of the environment's first joint (a valve)
    # and the fingers' opening [m].
    poses: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    joint: np.ndarray = field(default_factory=lambda: np.zeros(0))
    opening: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def peak_force(self) -> float:
        return float(np.max(np.linalg.norm(self.force, axis=1))) if len(self.force) else 0.0


def simulate(
    drive: Callable[[Measured], Command],
    environment: str,
    tool: str,
    change: SceneChange | None = None,
    seed: int = 0,
    max_s: float = 60.0,
    until: Callable[[], bool] = lambda: False,
    scene_seed: int | None = None,
    person: Callable | None = None,
) -> Run:
    """Step the commanded scene (`seed` the scene's draw, sensor bias and noise), each
    sample sending `drive(measured)`'s command, until `until()` or `max_s`. `person(
    session, t)`: forces by script on the tool (execute_plans.Person)."""
    box = CommandMailbox(CommandLimits(), clock=lambda: sess.k / RATE_HZ)
    sess = CommandedSession(box, environment, tool, rate_hz=RATE_HZ, seed=seed)
    rows: list = []
    try:
        if change is not None:
            change_scene(sess, change)
        c = sess.client
        if person is not None:
            sess.external = lambda t: person(sess, t)
        start = {
            n: np.array(c.getBasePositionAndOrientation(b)[0]) for n, b in sess.env.bodies.items()
        }
        valve = sess.env.bodies.get('valve')
        joint, opening = [], []
        sample, _ = sess.step()
        while sess.k / RATE_HZ < max_s and not until():
            if valve is not None:
                joint.append(c.getJointState(valve, 0)[0])
            opening.append(sess.robot.opening)
            m = Measured(
                sample.t,
                sample.position,
                sample.orientation,
                sample.force,
                sample.torque,
                sample.gripper_width,
            )
            cmd = drive(m)
            box.offer_target(cmd.position, cmd.orientation)
            box.offer_wrench(cmd.force, cmd.torque)
            if cmd.opening is not None:
                box.offer_opening(cmd.opening)
            rows.append(sample)
            sample, _ = sess.step()
        poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for n, b in sess.env.bodies.items():
            p, o = c.getBasePositionAndOrientation(b)
            poses[n] = (np.array(p), np.array(o))
        moved = {n: poses[n][0] - start[n] for n in poses}
        params = dict(sess.env.params, centre=sess.env.centre.copy())
    finally:
        sess.close()
    samples = Samples.of(rows)
    return Run(
        samples.t,
        samples.position,
        samples.force,
        None,
        moved,
        samples,
        poses,
        params,
        np.array(joint),
        np.array(opening),
    )


def run_program(
    program: Program,
    environment: str,
    tool: str,
    change: SceneChange | None = None,
    seed: int = 0,
    limits: ExecutionLimits | None = None,
    max_s: float = 120.0,
    person=None,
) -> Run:
    """Execute `program` in the scene, changed by `change`; the run with its runner. A
    `person` (execute_plans.Person) is started when the program reaches its first skill."""
    runner = ProgramRunner(program, limits)
    drive = runner.step
    if person is not None:
        first = next(i for i, s in enumerate(program.steps) if isinstance(s, SkillInstance))

        def drive(m: Measured) -> Command:
            if runner.index >= first:
                person.start(m.t)
            return runner.step(m)

    run = simulate(
        drive, environment, tool, change, seed, max_s, lambda: runner.ended, None, person
    )
    run.runner = runner
    return run


def replay(
    samples: Samples, environment: str, tool: str, change=None, seed: int = 0, person=None
) -> Run:
    """The baseline: the taught poses replayed as the targets in position control (and
    the taught finger widths, where the fingers moved). A `person` pulls from its start."""
    t0 = float(samples.t[0])
    w = samples.gripper_width
    fingers = bool(np.isfinite(w).all() and np.ptp(w) > 0.05)

    def drive(m: Measured) -> Command:
        k = min(int(round((m.t - t0) * RATE_HZ)), len(samples) - 1)
        k = max(k, 0)
        opening = float(np.clip(w[k], 0.0, 1.0)) if fingers else None
        return Command(
            samples.position[k], samples.orientation[k], np.zeros(3), np.zeros(3), opening
        )

    span = float(samples.t[-1] - t0) + 0.5
    return simulate(drive, environment, tool, change, seed, span, person=person)


# --------------------------------------------------------------------- the teacher
def _waypoints(legs: list[tuple], p0, q0) -> Callable[[Measured], Command]:
    """Targets along straight legs (duration [s], end point[, end orientation, opening]),
    the orientation slerped (None: kept), the fingers' opening (None: kept)."""
    ends = np.cumsum([leg[0] for leg in legs])
    points = [np.asarray(p0, float)] + [np.asarray(leg[1], float) for leg in legs]
    orns = [np.asarray(q0, float)]
    widths: list[float | None] = [None]
    for leg in legs:
        q = leg[2] if len(leg) > 2 and leg[2] is not None else orns[-1]
        orns.append(np.asarray(q, float))
        widths.append(leg[3] if len(leg) > 3 and leg[3] is not None else widths[-1])

    def drive(m: Measured) -> Command:
        t = m.t
        k = int(np.searchsorted(ends, t))
        if k >= len(legs):
            return Command(points[-1], orns[-1], np.zeros(3), np.zeros(3), widths[-1])
        t_in = t - (ends[k - 1] if k else 0.0)
        s = min(max(t_in / legs[k][0], 0.0), 1.0)
        return Command(
            points[k] + s * (points[k + 1] - points[k]),
            slerp(orns[k], orns[k + 1], s),
            np.zeros(3),
            np.zeros(3),
            widths[k + 1],
        )

    drive.span = float(ends[-1])  # type: ignore[attr-defined]
    return drive


def _plan(skill: str, env, start: np.ndarray, force: float) -> list[tuple[float, np.ndarray]]:
    top = float(env.params.get('top', 0.0))
    c = env.centre
    over = np.array([c[0], c[1], top])
    press_to = over - [0.0, 0.0, force / K_LIN + 0.001]
    up = over + [0.0, 0.0, 0.08]
    if skill == 'touch':
        return [(2.0, over + [0, 0, 0.01]), (1.6, over - [0, 0, 0.006]), (1.5, up)]
    if skill == 'press':
        return [(2.0, over + [0, 0, 0.01]), (1.0, press_to), (1.5, press_to), (1.5, up)]
    if skill == 'press_and_slide':
        slide = [0.06, 0.0, 0.0]
        return [
            (2.0, over + [0, 0, 0.01]),
            (1.0, press_to),
            (0.5, press_to),
            (3.0, press_to + slide),
            (1.5, up + slide),
        ]
    if skill == 'push':
        half = float(env.params['size'][0]) / 2
        face = np.array([c[0] - half - 0.004, c[1], min(top / 2, 0.04)])
        back = face - [0.04, 0.0, 0.0]
        return [
            (1.5, start - [half + 0.04, 0.0, 0.0]),
            (1.5, back),
            (1.0, face + [0.002, 0, 0]),
            (3.0, face + [0.062, 0.0, 0.0]),
            (1.0, face + [0.03, 0.0, 0.0]),
            (1.5, face + [0.03, 0.0, top + 0.05]),
        ]
    raise ValueError(f'the simulated teacher has no demonstration of {skill}')


def _plan_more(skill: str, env, start, q0, force: float, seed: int) -> list[tuple]:
    rng = np.random.default_rng(50_000 + seed)
    if skill == 'insert':
        return plans.plan_insert(env, start, q0, force)
    if skill == 'contour':
        return plans.plan_contour(env, start, q0, force)
    if skill == 'turn':
        angle = float(rng.uniform(0.6, 1.4)) * (1 if rng.random() < 0.5 else -1)
        return plans.plan_turn(env, start, q0, angle)
    if skill == 'hand_over':
        return plans.plan_hand_over(env, start, q0)
    return _plan(skill, env, start, force)


def teacher_person(seed: int) -> plans.Person:
    """The person of the teacher's hand-over demonstration: a pull from HANDOVER_PULL_S,
    away from the robot and down, 6..12 N."""
    rng = np.random.default_rng(60_000 + seed)
    el = float(rng.uniform(-0.6, 0.0))
    az = float(rng.uniform(-0.5, 0.5))
    d = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
    return plans.Person(d, float(rng.uniform(6.0, 12.0)), 0.3, plans.HANDOVER_PULL_S)


def teach(
    skill: str, environment: str, tool: str = 'gripper', seed: int = 0, force: float = 8.0
) -> tuple[SkillInstance, Samples, Program]:
    """A demonstration of `skill` in the unchanged scene, its instance and its program."""
    box = CommandMailbox(CommandLimits())
    sess = CommandedSession(box, environment, tool, rate_hz=RATE_HZ, seed=seed)
    try:
        start, q0 = sess.robot.tcp_pos.copy(), sess.robot.tcp_orn.copy()
        legs = _plan_more(skill, sess.env, start, q0, force, seed)
    finally:
        sess.close()
    drive = _waypoints(legs, start, q0)
    person = teacher_person(seed) if skill == 'hand_over' else None
    run = simulate(drive, environment, tool, None, seed, drive.span + 0.5, person=person)  # type: ignore[attr-defined]
    assert run.samples is not None
    inst = extract(run.samples, skill, window_id=1)
    program = program_from_session(
        [(inst, run.samples)], scene={'environment': environment, 'tool': tool}
    )
    return inst, run.samples, program


def teach_session(
    environment: str = 'peg_hole', tool: str = 'cylinder', seed: int = 0, force: float = 8.0
) -> tuple[list[tuple[SkillInstance, Samples]], Program]:
    """One demonstration of two skills in one scene, a touch on the part's top beside the
    hole and then the insert (sim/teaching/execute_plans.py), cut into its two windows
    where the touch's retreat ends; their instances and the session's program."""
    box = CommandMailbox(CommandLimits())
    sess = CommandedSession(box, environment, tool, rate_hz=RATE_HZ, seed=seed)
    try:
        start, q0 = sess.robot.tcp_pos.copy(), sess.robot.tcp_orn.copy()
        env = sess.env
        top = float(env.params['top'])
        beside = np.array([env.centre[0] + 0.03, env.centre[1] + 0.03, top])
        touch = [
            (2.0, beside + [0.0, 0.0, 0.01]),
            (1.6, beside - [0.0, 0.0, 0.006]),
            (1.5, beside + [0.0, 0.0, 0.06]),
        ]
        legs = touch + plans.plan_insert(env, beside + [0.0, 0.0, 0.06], q0, force)
    finally:
        sess.close()
    drive = _waypoints(legs, start, q0)
    run = simulate(drive, environment, tool, None, seed, drive.span + 0.5)  # type: ignore[attr-defined]
    s = run.samples
    assert s is not None
    cut = int(np.searchsorted(s.t, sum(leg[0] for leg in touch)))
    windows = [(s.slice(0, cut), 'touch'), (s.slice(cut, len(s)), 'insert')]
    taught = [(extract(w, skill, window_id=i + 1), w) for i, (w, skill) in enumerate(windows)]
    program = program_from_session(taught, scene={'environment': environment, 'tool': tool})
    return taught, program
