"""What a real wrist F/T sensor feels besides the contacts, as an option of the simulated
one (off by default: the simulated sensor then reads contacts, already compensated).

A real sensor between the flange and the hand carries the hand's, the fingers' and the
held tool's weight, plus a bias fixed to the sensor (so it turns with the hand and looks
pose-dependent in the base frame), and its own noise. `WristLoad` adds those to the
contact wrench: masses and centres of mass from the simulator's own model, an extra mass
for a heavier tool or a held object (felt by the sensor only, as if the arm's controller
carried it), moments about the sensor point like the contact sums. Inertial forces of the
payload are not modelled (docs/simulation.md: up to about 1 N in fast free motion).

`still_poses` runs the arm through a few orientations and holds each still: the
recording `kroco calibrate-payload` identifies a payload from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from kroco_ros.core.geometry import cross_f, quat_mul

from ..robot import FINGER_JOINTS, HAND_LINK, Q_REST, TOOL_LINK, Panda, Target
from ..world import GRAVITY, new_client, physics_rate


@dataclass(frozen=True)
class WristLoad:
    weight: bool = True  # the hand's, fingers' and tool's weight, from the model
    extra_mass: float = 0.0  # [kg] a heavier tool or a held object
    extra_com: tuple[float, float, float] = (0.0, 0.0, 0.15)  # [m] hand frame, from the sensor
    force_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [N] fixed to the sensor
    torque_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [Nm]
    force_noise: float = 0.0  # [N] extra white noise, std per axis and sample
    torque_noise: float = 0.0  # [Nm]
    seed: int = 0  # of the extra noise (its own generator: the teacher's draws stay as they are)

    def rng(self, demo_id: int) -> np.random.Generator:
        return np.random.default_rng((self.seed, int(demo_id), 0x5E45))

    def wrench(self, robot: Panda, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """The load on the sensor now: (force, moment about the sensor point), base frame."""
        c, rid = robot.c, robot.id
        g = np.array([0.0, 0.0, -GRAVITY])  # world; the base is only turned about z
        origin = robot.sensor_pos_w
        R = robot.hand_R_w
        f = np.zeros(3)
        m = np.zeros(3)
        if self.weight:
            links = [HAND_LINK, *FINGER_JOINTS] + ([TOOL_LINK] if robot.has_tool_link else [])
            for link in links:
                mass = _mass(robot, link)
                com = np.asarray(c.getLinkState(rid, link)[0])
                f += mass * g
                m += _cross(com - origin, mass * g)
        if self.extra_mass:
            w = self.extra_mass * g
            f += w
            m += _cross(R @ np.asarray(self.extra_com), w)
        f += R @ np.asarray(self.force_bias)
        m += R @ np.asarray(self.torque_bias)
        if self.force_noise:
            f += rng.normal(0.0, self.force_noise, 3)
        if self.torque_noise:
            m += rng.normal(0.0, self.torque_noise, 3)
        return robot.to_base(f), robot.to_base(m)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.cross of two 3-vectors, bit for bit, at a fraction of its cost (once a sample
    per link: cross_f)."""
    return np.array(cross_f(a.tolist(), b.tolist()))


def _mass(robot: Panda, link: int) -> float:
    cache = robot.__dict__.setdefault('_link_masses', {})
    if link not in cache:
        cache[link] = float(robot.c.getDynamicsInfo(robot.id, link)[0])
    return cache[link]


def still_poses(
    tool,
    load: WristLoad,
    tilts_deg=((0, 0), (35, 0), (-35, 0), (0, 35), (0, -35), (25, 25)),
    rate_hz: float = 250.0,
    move_s: float = 1.5,
    hold_s: float = 2.5,
    physics_hz: float = 1000.0,
):
    """The arm in free space holding `tool`, turned to each (roll, pitch) tilt of the
    gripper-down orientation and held still. Returns arrays t, position, orientation,
    force, torque (base frame), sampled at `rate_hz`."""
    physics_hz, substeps = physics_rate(rate_hz, physics_hz)
    c = new_client(physics_hz)
    try:
        robot = Panda(c, tool, 0.0, Q_REST, physics_hz)
        down = np.array(pb.getQuaternionFromEuler((np.pi, 0.0, 0.0)))
        pos = np.array([0.5, 0.0, 0.45])
        robot.reset_pose(pos, down)
        rng = load.rng(0)
        out: dict[str, list] = {k: [] for k in ('t', 'position', 'orientation', 'force', 'torque')}
        prev = down
        k = 0
        for roll, pitch in tilts_deg:
            tilt = np.array(pb.getQuaternionFromEuler((np.radians(roll), np.radians(pitch), 0)))
            goal = quat_mul(tilt, down)
            n_move, n_hold = int(move_s * rate_hz), int(hold_s * rate_hz)
            for i in range(n_move + n_hold):
                a = min(1.0, (i + 1) / n_move)
                s = a * a * (3 - 2 * a)  # smooth start and stop
                q = np.array(pb.getQuaternionSlerp(prev.tolist(), goal.tolist(), s))
                for _ in range(substeps):
                    robot.control(Target(pos, q))
                    c.stepSimulation()
                    robot.update_state()
                k += 1
                f, m, _ = robot.contact_wrench()
                lf, lm = load.wrench(robot, rng)
                out['t'].append(k / rate_hz)
                out['position'].append(robot.tcp_pos.copy())
                out['orientation'].append(robot.tcp_orn.copy())
                out['force'].append(f + lf)
                out['torque'].append(m + lm)
            prev = goal
        return {k: np.array(v) for k, v in out.items()}
    finally:
        c.disconnect()
