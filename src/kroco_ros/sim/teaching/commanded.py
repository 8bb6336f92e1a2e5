"""The teaching scene with no scripted teacher: the arm follows the command interface
(docs/contract.md "Commanding the arm"; the driver's `teacher:=none`).

A `CommandedSession` builds one scene (an environment of sim/scenes.yaml with a tool, the
robot base at yaw 0 on the table, the work point `REACH` m in front of it) and puts the
tool centre point `START_CLEARANCE` m above the highest point of the environment, over its
work point, the hand pointing down. Each physics step it reads the commands once
(core/commanding.py `CommandMailbox.read`) and makes them the Cartesian impedance target
(sim/robot.py `Target`): a new target pose is moved to within the step limits of where the
tool is when it is taken, the target wrench is the controller's feedforward (what the
robot exerts on the environment), the finger width its opening, and an abort makes the
pose the tool is at the target. It streams samples as `TeachingSession` does (same
interface, same sensor: contacts, bias and noise), never done and with no annotations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from kroco_ros.core.commanding import CommandLimits, CommandMailbox, clamp_pose

from ..robot import FINGER_MAX_OPENING, HAND_LINK, JOINT_NAMES, Q_REST, TOOL_LINK, Panda, Target
from ..tools import load_tools
from ..world import new_client, physics_rate
from .environments import build, check_plain_shapes
from .grasp import GraspStatus
from .holes import make_hole
from .motion import hand_down
from .scenes import load_scenes
from .session import PHYSICS_HZ, Sample

REACH = 0.5  # [m] the work point in front of the base
START_CLEARANCE = 0.10  # [m] the tool centre point above the environment's highest point
# The translational damping of the commanded arm [Ns/m]: the teacher's 70 (robot.py Gains,
# a hand on the arm damps it too) lets a 5 cm target step overshoot by 14 mm and ring for
# 0.7 s; 200 is about critical (measured at 1 kHz: <= 1 mm overshoot, within 2 mm in
# 0.34 s, docs/simulation.md "Commanding the simulated arm").
COMMANDED_D_LIN = 200.0


class CommandedSession:
    """One scene commanded through `commands`; `warn(kind, text)` gets what a limit did."""

    def __init__(
        self,
        commands: CommandMailbox,
        environment: str = 'table',
        tool: str = 'gripper',
        rate_hz: float = 250.0,
        seed: int = 0,
        warn: Callable[[str, str], None] | None = None,
        physics_hz: float = PHYSICS_HZ,
    ):
        cfg = load_scenes()
        if environment not in cfg['environments']:
            raise ValueError(f'no environment {environment!r} in sim/scenes.yaml')
        self.commands = commands
        self.limits: CommandLimits = commands.limits
        self.warn = warn or (lambda kind, text: None)
        self.rate_hz = float(rate_hz)
        self.physics_hz, self.substeps = physics_rate(self.rate_hz, physics_hz)
        self.joint_names = list(JOINT_NAMES)
        self.environment, self.tool_name = environment, tool
        self.tool = load_tools()[tool]
        rng = np.random.default_rng(seed)
        self.client = c = new_client(self.physics_hz)
        centre = np.array([REACH, 0.0, 0.0])
        self.robot, self.env = build(
            c, lambda: Panda(c, self.tool, 0.0, Q_REST, self.physics_hz), environment, rng, centre
        )
        if self.env.kind == 'hole':
            make_hole(c, self.env, self.tool, 0.0)  # sized to the peg, the base at yaw 0
        check_plain_shapes(c)
        # Forces applied by script on the tool (a person's hand, hand-over): t [s] -> a
        # list of (force, point) in the world frame; the wrist senses them.
        self.external: Callable[[float], list[tuple[np.ndarray, np.ndarray]]] | None = None
        top = max(
            (c.getAABB(b)[1][2] for name, b in self.env.bodies.items() if name != 'table'),
            default=0.0,
        )
        start = centre + [0.0, 0.0, top + START_CLEARANCE]
        self.robot.reset_pose(start, hand_down(0.0))
        r = self.robot
        r.gains = replace(r.gains, d_lin=COMMANDED_D_LIN)
        self.target = Target(r.tcp_pos.copy(), r.tcp_orn.copy(), opening=r.opening_cmd)
        s = cfg['sensor']
        self.force_bias = rng.normal(0.0, s['force_bias'], 3)
        self.torque_bias = rng.normal(0.0, s['torque_bias'], 3)
        self.force_noise, self.torque_noise = float(s['force_noise']), float(s['torque_noise'])
        self.noise = np.random.default_rng(rng.integers(2**63))
        self._seen = (0, 0)  # the target and abort numbers taken
        self._grasp = GraspStatus(r.opening_cmd, self.tool.held)
        self.k = 0
        self.done = False  # never: it runs until stopped

    # ---------------------------------------------------------------- commands
    def _apply(self) -> None:
        """Read the commands once and make them this physics step's target."""
        cmd = self.commands.read()
        r, t = self.robot, self.target
        if cmd.abort_seq != self._seen[1]:
            # Hold where the tool is; the fingers keep their command (a grasp stays).
            t.position, t.orientation = r.tcp_pos.copy(), r.tcp_orn.copy()
            self._seen = (cmd.target_seq, cmd.abort_seq)
        elif cmd.target_seq != self._seen[0] and cmd.target is not None:
            lim = self.limits
            p, q, clamped = clamp_pose(
                cmd.target[0],
                cmd.target[1],
                r.tcp_pos,
                r.tcp_orn,
                lim.max_target_step_m,
                lim.max_target_step_rad,
            )
            if clamped:
                self.warn(
                    'target_step',
                    f'target_frame farther than {lim.max_target_step_m:g} m or '
                    f'{lim.max_target_step_rad:g} rad from the tool: moved that close',
                )
            t.position, t.orientation = p, q
            self._seen = (cmd.target_seq, self._seen[1])
        w = cmd.wrench
        t.feedforward, t.feedforward_moment = w[:3], w[3:]
        if cmd.opening is not None:
            t.opening = (1.0 - cmd.opening) * FINGER_MAX_OPENING

    # ------------------------------------------------------------------ stream
    def step(self) -> tuple[Sample, None]:
        """Advance one sample period; the sample at its end (and no annotation)."""
        r, c = self.robot, self.client
        step = c.stepSimulation
        link = TOOL_LINK if r.has_tool_link else HAND_LINK
        ext: list = []
        for i in range(self.substeps):
            self._apply()
            r.control(self.target)
            if self.external is not None:
                ext = self.external((self.k * self.substeps + i) / self.physics_hz)
                for fe, pe in ext:
                    c.applyExternalForce(r.id, link, list(map(float, fe)), list(map(float, pe)), 1)
            step()
            r.update_state()
        self.k += 1
        f, m, _ = r.contact_wrench(ext)
        R = r.R_base.T @ r.hand_R_w
        f = f + R @ self.force_bias + self.noise.normal(0.0, self.force_noise, 3)
        m = m + R @ self.torque_bias + self.noise.normal(0.0, self.torque_noise, 3)
        width = float(min(max(1.0 - r.opening / FINGER_MAX_OPENING, 0.0), 1.0))
        sample = Sample(
            self.k / self.rate_hz,
            r.tcp_pos.copy(),
            r.tcp_orn.copy(),
            f,
            m,
            width,
            self._grasp.update(r, self.tool.held),
            r.q.copy(),
            r.qd.copy(),
            r.joint_efforts(),
        )
        return sample, None

    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client = None
