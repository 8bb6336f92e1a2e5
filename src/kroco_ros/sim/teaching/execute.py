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
from kroco_ros.core.geometry import axis_angle_quat, quat_mul, rotate
from kroco_ros.core.instances import SkillInstance, extract
from kroco_ros.core.samples import Samples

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
) -> Run:
    """Step the commanded scene (`seed` the scene's draw, sensor bias and noise), each
    sample sending `drive(measured)`'s command, until `until()` or `max_s`."""
    box = CommandMailbox(CommandLimits(), clock=lambda: sess.k / RATE_HZ)
    sess = CommandedSession(box, environment, tool, rate_hz=RATE_HZ, seed=seed)
    rows: list = []
    try:
        if change is not None:
            change_scene(sess, change)
        c = sess.client
        start = {
            n: np.array(c.getBasePositionAndOrientation(b)[0]) for n, b in sess.env.bodies.items()
        }
        sample, _ = sess.step()
        while sess.k / RATE_HZ < max_s and not until():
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
        moved = {
            n: np.array(c.getBasePositionAndOrientation(b)[0]) - start[n]
            for n, b in sess.env.bodies.items()
        }
    finally:
        sess.close()
    samples = Samples.of(rows)
    return Run(samples.t, samples.position, samples.force, None, moved, samples)


def run_program(
    program: Program,
    environment: str,
    tool: str,
    change: SceneChange | None = None,
    seed: int = 0,
    limits: ExecutionLimits | None = None,
    max_s: float = 120.0,
) -> Run:
    """Execute `program` in the scene, changed by `change`; the run with its runner."""
    runner = ProgramRunner(program, limits)
    run = simulate(runner.step, environment, tool, change, seed, max_s, lambda: runner.ended)
    run.runner = runner
    return run


def replay(samples: Samples, environment: str, tool: str, change=None, seed: int = 0) -> Run:
    """The baseline: the taught poses replayed as the targets in position control."""
    t0 = float(samples.t[0])

    def drive(m: Measured) -> Command:
        k = min(int(round((m.t - t0) * RATE_HZ)), len(samples) - 1)
        k = max(k, 0)
        return Command(samples.position[k], samples.orientation[k], np.zeros(3), np.zeros(3))

    span = float(samples.t[-1] - t0) + 0.5
    return simulate(drive, environment, tool, change, seed, span)


# --------------------------------------------------------------------- the teacher
def _waypoints(legs: list[tuple[float, np.ndarray]], p0, q0) -> Callable[[Measured], Command]:
    """Targets along straight legs (duration [s], end point), the orientation held."""
    ends = np.cumsum([d for d, _ in legs])
    points = [np.asarray(p0, float)] + [np.asarray(p, float) for _, p in legs]

    def drive(m: Measured) -> Command:
        t = m.t
        k = int(np.searchsorted(ends, t))
        if k >= len(legs):
            return Command(points[-1], q0, np.zeros(3), np.zeros(3))
        t_in = t - (ends[k - 1] if k else 0.0)
        s = min(max(t_in / legs[k][0], 0.0), 1.0)
        return Command(points[k] + s * (points[k + 1] - points[k]), q0, np.zeros(3), np.zeros(3))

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


def teach(
    skill: str, environment: str, tool: str = 'gripper', seed: int = 0, force: float = 8.0
) -> tuple[SkillInstance, Samples, Program]:
    """A demonstration of `skill` in the unchanged scene, its instance and its program."""
    box = CommandMailbox(CommandLimits())
    sess = CommandedSession(box, environment, tool, rate_hz=RATE_HZ, seed=seed)
    try:
        start, q0 = sess.robot.tcp_pos.copy(), sess.robot.tcp_orn.copy()
        legs = _plan(skill, sess.env, start, force)
    finally:
        sess.close()
    drive = _waypoints(legs, start, q0)
    run = simulate(drive, environment, tool, None, seed, drive.span + 0.5)  # type: ignore[attr-defined]
    assert run.samples is not None
    inst = extract(run.samples, skill, window_id=1)
    program = program_from_session(
        [(inst, run.samples)], scene={'environment': environment, 'tool': tool}
    )
    return inst, run.samples, program
