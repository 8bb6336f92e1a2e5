"""Ground truth for the simulator's physics audit (issue 19): the power the environment
puts into the robot, from PyBullet's own contact points, one physics step at a time.

The environment's power on the robot is the sum over contact points of the contact force
on the robot times the velocity of the robot's point there (`contact_power`). That is the
physically right measure: a wrist sensor's force times the tool centre point's velocity
(the work a recorded dataset shows) misses the moment's share (M . omega, all of a turn's
work) and the lever arm between the centre point and the contact; the sensor's whole
wrench about the sensor point times the hand's twist (`sensor_power`) is the same as the
contact sum while everything in contact moves rigidly with the hand.

Friction acting on a sliding contact dissipates: its force on the robot times the
velocity of the robot's point relative to the environment's (`Power.slip`) is never
positive. The normal force stores energy in a contact's give and returns it at a release
(elastic give-back); a passive environment, starting unloaded, has at no time returned
more than it took, so the work it has done on the robot is never above zero. A person's
hand (hand-over) is not passive.

Used by tests/sim/test_sim_audit.py and bench/sim_physics_table.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..robot import HAND_LINK, Panda
from .motion import CONTACT
from .session import Demonstration


@dataclass(frozen=True)
class Power:
    """The contacts' power on the robot at one physics step [W] (world frame)."""

    normal: float = 0.0  # sum of f_normal . v_robot
    friction: float = 0.0  # sum of f_friction . v_robot
    slip: float = 0.0  # sum of f_friction . (v_robot - v_environment): dissipation, <= 0
    points: int = 0  # contact points on the sensed links
    # The sum of the normal forces on the robot [N] (world): along the environment's
    # outward normal, from the environment into the robot.
    normal_force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    where: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m] world: the last point, on the robot


def _frame(c, body: int, link: int):
    """Where the centre of mass of `link` of `body` is and how fast it moves (world)."""
    if link < 0:
        pos, _ = c.getBasePositionAndOrientation(body)
        v, w = c.getBaseVelocity(body)
        return pos, v, w
    ls = c.getLinkState(body, link, computeLinkVelocity=1)
    return ls[0], ls[6], ls[7]  # the link's centre of mass and its velocities


def _point_velocity(frame, point) -> tuple[float, float, float]:
    """World velocity of the world point `point` moving with a body `frame` (_frame)."""
    pos, v, w = frame
    # v + w x (point - pos), in plain floats (numpy's cross costs more than the physics).
    rx, ry, rz = point[0] - pos[0], point[1] - pos[1], point[2] - pos[2]
    return (
        v[0] + w[1] * rz - w[2] * ry,
        v[1] + w[2] * rx - w[0] * rz,
        v[2] + w[0] * ry - w[1] * rx,
    )


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def contact_power(robot: Panda) -> Power:
    """The power of the contact forces on the robot's sensed links (hand, fingers, tool)
    in the last physics step, with the forces exactly as the wrist sensor sums them."""
    c = robot.c
    normal = friction = slip = 0.0
    n = 0
    fsum = [0.0, 0.0, 0.0]
    where = (0.0, 0.0, 0.0)
    frames: dict[tuple[int, int], tuple] = {}
    for cp in c.getContactPoints(bodyA=robot.id):
        if cp[3] not in robot.sensed_links or cp[2] == robot.id:
            continue
        # The forces on the robot exactly as the sensor takes them (robot.py): the normal
        # along the normal on B, the friction as reported (docs/simulation.md "Wrist
        # force/torque"); if that rule broke, friction would show positive work here.
        on_b, fn, f1, dir1, f2, dir2 = cp[7], cp[9], cp[10], cp[11], cp[12], cp[13]
        ft = tuple(f1 * dir1[i] + f2 * dir2[i] for i in range(3))
        for key in ((robot.id, cp[3]), (cp[2], cp[4])):
            if key not in frames:
                frames[key] = _frame(c, *key)
        va = _point_velocity(frames[robot.id, cp[3]], cp[5])
        vb = _point_velocity(frames[cp[2], cp[4]], cp[6])
        normal += fn * _dot(on_b, va)
        friction += _dot(ft, va)
        slip += _dot(ft, tuple(a - b for a, b in zip(va, vb)))
        for i in range(3):
            fsum[i] += fn * on_b[i]
        where = cp[5]
        n += 1
    return Power(normal, friction, slip, n, (fsum[0], fsum[1], fsum[2]), where)


def sensor_power(robot: Panda, force_w, moment_w) -> float:
    """Power of a wrench (force, moment about the sensor point; world frame) acting on the
    hand, rigid with the tool: F . v_sensor + M . omega [W]."""
    hand = _frame(robot.c, robot.id, HAND_LINK)
    return _dot(force_w, _point_velocity(hand, robot.sensor_pos_w)) + _dot(moment_w, hand[2])


@dataclass
class Audit:
    """A demonstration sensed at every physics step, with the ground truth beside it."""

    skill: str
    tool: str
    environment: str
    dt: float
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [s] from the start
    phase: np.ndarray = field(default_factory=lambda: np.zeros(0, int))  # plan phase index
    kind: list[str] = field(default_factory=list)  # the phase's kind per step
    force: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # published, base
    torque: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    position: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # TCP, base
    orientation: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # TCP, base
    omega: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # hand, base
    normal_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # base
    where: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # contact point, base
    normal: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [W] contact power parts
    friction: np.ndarray = field(default_factory=lambda: np.zeros(0))
    slip: np.ndarray = field(default_factory=lambda: np.zeros(0))
    points: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    person: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [W] forces by script
    coupling: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [W] a key's drive
    sensor: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [W] sensor_power
    info: dict = field(default_factory=dict)  # the plan's info, the scene's params

    @property
    def environment_power(self) -> np.ndarray:
        """All the environment's power on the robot [W]: contacts and a key's drive (a
        person's hand is not the environment)."""
        return self.normal + self.friction + self.coupling

    def work(self, power: np.ndarray, sel=None) -> float:
        """The integral of `power` over the steps `sel` (all by default) [J]."""
        p = power if sel is None else power[sel]
        return float(np.sum(p) * self.dt)


def audit(d: Demonstration) -> Audit:
    """Run `d` to its end, sensed at every physics step (make it with rate_hz equal to its
    physics rate), recording the ground truth beside what the sensor publishes, with the
    sensor's bias and noise switched off."""
    if d.substeps != 1:
        raise ValueError('audit a demonstration sensed at its physics rate (one step a sample)')
    d.force_bias[:] = 0.0
    d.torque_bias[:] = 0.0
    d.force_noise = d.torque_noise = 0.0
    r = d.robot
    rows: dict[str, list] = {k: [] for k in Audit.__dataclass_fields__ if k not in _META}
    try:
        while not d.finished:
            s = d.step()
            t_local = d.t_start + d.k / d.rate_hz
            i = d.plan.phase_at(t_local)[0]
            p = contact_power(r)
            hand = _frame(r.c, r.id, HAND_LINK)
            person = 0.0
            for f, pt in d.plan.external_at(min(t_local, d.plan.duration)):
                # At the tool centre point unless the plan says where (Demonstration).
                person += _dot(f, _point_velocity(hand, r.tcp_pos_w if pt is None else pt))
            coupling = 0.0
            if d.plan.coupling is not None:
                coupling = _dot(d.plan.coupling.moment_w(), hand[2])
            rows['t'].append(t_local)
            rows['phase'].append(i)
            rows['kind'].append(d.plan.phases[i].kind)
            rows['force'].append(s.force)
            rows['torque'].append(s.torque)
            rows['position'].append(s.position)
            rows['orientation'].append(s.orientation)
            rows['velocity'].append(r.tcp_vel.copy())
            rows['omega'].append(r.tcp_omega.copy())
            rows['normal_force'].append(r.to_base(p.normal_force))
            rows['where'].append(r.point_to_base(p.where))
            rows['normal'].append(p.normal)
            rows['friction'].append(p.friction)
            rows['slip'].append(p.slip)
            rows['points'].append(p.points)
            rows['person'].append(person)
            rows['coupling'].append(coupling)
            rows['sensor'].append(sensor_power(r, r.R_base @ s.force, r.R_base @ s.torque))
        ann = d.annotation()  # the first and last touch, on the session's clock
        kinds = [ph.kind for ph in d.plan.phases]
        first, last = kinds.index(CONTACT), len(kinds) - kinds[::-1].index(CONTACT)
        info = {
            **d.scene.env.params,
            **d.plan.info,
            'mounting': dict(d.mounting),
            'contact': (ann.start - d.t0, ann.end - d.t0),
            # From the start of the plan's first contact phase to the end of its last.
            'planned_contact': (d.plan.phase_start(first), d.plan.phase_start(last)),
            'R_base': d.robot.R_base.copy(),
        }
        out = Audit(d.skill, d.tool_name, d.env_name, 1.0 / d.physics_hz, info=info)
    finally:
        d.close()
    for k, v in rows.items():
        setattr(out, k, v if k == 'kind' else np.array(v))
    return out


_META = ('skill', 'tool', 'environment', 'dt', 'info')
