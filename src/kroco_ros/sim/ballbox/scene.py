"""The ball-in-box scene of the force-domain LfD paper (its Fig. 2), in PyBullet.

The Panda holds a closed box with a hole in its +x wall, next to the +y wall; a steel
ball rolls inside. The arm is position-controlled and executes joint velocity commands
(what a ros2_control velocity controller does on a stiff arm, as the paper's Staubli did
under teleoperation). The wrist sensor sits between hand and box, so it feels what a
real one does: the box's weight and inertia as well as the ball, plus a per-run bias and
white noise (docs/simulation.md). It reports the wrench the box exerts on the hand, in
the base frame, moments about the sensor point (the flange, origin of the hand frame).

The sensor is the box's Newton-Euler balance from the simulator's own state: weight,
inertia (linear and angular accelerations from the box link's velocities one sample
period apart) and the ball's contact forces on the box, averaged over the period's
physics steps. PyBullet's joint force/torque sensor on the fixed box joint was tried
first: it matched the weight exactly at rest (0.001 N) but was 1.5 N off in z while the
wrist turned at a constant 0.48 rad/s, where the box's true inertial force is about
0.02 N; so it is not used.

Box frame: origin at the box centre, z normal to the bottom (up at home), x toward the
hole wall, y toward the wall next to the hole.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from kroco_ros.core.geometry import quat_to_matrix_f
from kroco_ros.core.policy.limits import limit_velocity

from ..robot import ARM_JOINTS, HAND_LINK, panda_urdf
from ..world import GRAVITY, new_client, quiet_stdout
from . import walls
from .spec import BallBoxSpec

BOX_JOINT = 12  # the box link, after hand (8), fingers (9, 10) and grasp target (11)
# Box axes in hand coordinates. At home the hand's z points back to the base and its x down:
# box x = -hand y (sideways, so the ball leaves the hole away from the arm), box y = hand z
# (the wall next to the hole faces the base), box z = -hand x (up).
R_HAND_BOX = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
JOINT_TORQUE_LIMITS = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])  # Panda [Nm]


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (fixed axes x, y, z) of a rotation matrix."""
    pitch = float(np.arcsin(-np.clip(R[2, 0], -1.0, 1.0)))
    roll = float(np.arctan2(R[2, 1], R[2, 2]))
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    return roll, pitch, yaw


def box_urdf(spec: BallBoxSpec) -> str:
    """URDF text of the box as a link fixed to the hand: its plates, a wall with a hole
    (the `walls` task: sim/ballbox/walls.py, with a ramp)."""
    shapes = []
    for (cx, cy, cz), (hx, hy, hz), (rr, rp, ry) in _plates(spec):
        geom = f'<geometry><box size="{2 * hx} {2 * hy} {2 * hz}"/></geometry>'
        origin = f'<origin xyz="{cx} {cy} {cz}" rpy="{rr} {rp} {ry}"/>'
        shapes.append(f'<collision>{origin}{geom}</collision>')
        shapes.append(
            f'<visual>{origin}{geom}<material name="box_plastic">'
            '<color rgba="0.9 0.9 0.95 0.4"/></material></visual>'
        )
    inertia = spec.box_inertia
    r, p, y = _rpy(R_HAND_BOX)
    return f"""
  <link name="kroco_ballbox">
    <inertial><origin xyz="0 0 0"/><mass value="{spec.box_mass}"/>
      <inertia ixx="{inertia[0, 0]}" ixy="0" ixz="0" iyy="{inertia[1, 1]}" iyz="0"
        izz="{inertia[2, 2]}"/></inertial>
    {''.join(shapes)}
  </link>
  <joint name="kroco_ballbox_joint" type="fixed">
    <parent link="panda_hand"/><child link="kroco_ballbox"/>
    <origin xyz="0 0 {spec.mount}" rpy="{r} {p} {y}"/>
  </joint>"""


def _plates(spec: BallBoxSpec) -> list:
    """(centre, half-size, rpy) of the box's plates in the box frame."""
    if spec.task == 'walls':
        return walls.plates(spec)
    if spec.task != 'corner':
        raise ValueError(f"task {spec.task!r}: 'corner' or 'walls'")
    lx, ly, lz = (v / 2 for v in spec.inner)
    t = spec.wall
    hw = spec.hole_width
    plates = [  # (centre, half-size) in the box frame
        ((0, 0, -lz - t / 2), (lx + t, ly + t, t / 2)),  # bottom
        ((0, 0, lz + t / 2), (lx + t, ly + t, t / 2)),  # lid
        ((-lx - t / 2, 0, 0), (t / 2, ly + t, lz)),  # -x wall
        ((0, -ly - t / 2, 0), (lx, t / 2, lz)),  # -y wall
        ((0, ly + t / 2, 0), (lx, t / 2, lz)),  # +y wall, next to the hole
        # +x wall from -y up to the hole, which spans y in [ly - hw, ly].
        ((lx + t / 2, (-ly + ly - hw) / 2, 0), (t / 2, (2 * ly - hw) / 2, lz)),
    ]
    return [(c, h, (0.0, 0.0, 0.0)) for c, h in plates]


@dataclass
class BallBoxSample:
    t: float  # [s] since the run started
    force: np.ndarray  # (3,) base frame [N], what the box exerts on the hand
    torque: np.ndarray  # (3,) base frame, about the sensor point [Nm]
    position: np.ndarray  # (3,) sensor point, base frame
    orientation: np.ndarray  # (4,) x y z w, sensor (hand) frame in the base frame
    joint_position: np.ndarray  # (7,)
    joint_velocity: np.ndarray  # (7,) measured
    command: np.ndarray  # (7,) joint velocity executed this period (after the limits)
    ball: np.ndarray  # (3,) ball centre in the box frame (ground truth, the teacher sees it)
    out: bool  # the ball has left the box


class BallBox:
    """One run: a fresh PyBullet client, the arm at home, the ball at `ball_xy` (box frame, m)."""

    def __init__(self, spec: BallBoxSpec, ball_xy, seed: int = 0, noise: bool = True):
        self.spec = spec
        self.rng = np.random.default_rng(seed)
        self.c = c = new_client(spec.physics_hz)
        self.substeps = max(1, round(spec.physics_hz / spec.sample_hz))
        self.dt = self.substeps / spec.physics_hz
        with quiet_stdout():
            self.id = c.loadURDF(
                panda_urdf(box_urdf(spec), 'ballbox'),
                [0, 0, 0],
                [0, 0, 0, 1],
                useFixedBase=True,
                flags=pb.URDF_USE_INERTIA_FROM_FILE,
            )
        for j in range(-1, c.getNumJoints(self.id)):
            c.changeDynamics(self.id, j, linearDamping=0.0, angularDamping=0.0)
        c.changeDynamics(self.id, BOX_JOINT, lateralFriction=spec.ball_friction)
        self.home = np.array(spec.home)
        for i, q in zip(ARM_JOINTS, self.home):
            c.resetJointState(self.id, i, float(q))
        for j in (9, 10):
            c.resetJointState(self.id, j, 0.0)
            c.setJointMotorControl2(self.id, j, pb.POSITION_CONTROL, targetPosition=0.0, force=20)
        self.q_target = self.home.copy()
        self.command = np.zeros(7)
        self._hold()
        # The ball, resting on the bottom.
        r = spec.ball_radius
        col = c.createCollisionShape(pb.GEOM_SPHERE, radius=r)
        vis = c.createVisualShape(pb.GEOM_SPHERE, radius=r, rgbaColor=[0.6, 0.6, 0.65, 1])
        z0 = walls.rest_height(spec, ball_xy) if spec.task == 'walls' else -spec.inner[2] / 2 + r
        p0 = self.box_to_world(np.array([ball_xy[0], ball_xy[1], z0 + 1e-4]))
        self.ball_id = c.createMultiBody(spec.ball_mass, col, vis, p0.tolist())
        c.changeDynamics(
            self.ball_id,
            -1,
            lateralFriction=spec.ball_friction,
            rollingFriction=spec.ball_rolling_friction,
            spinningFriction=spec.ball_rolling_friction,
            restitution=0.05,
            linearDamping=0.0,
            angularDamping=0.0,
            # A sleeping ball passes no weight to the box: a resting ball must weigh.
            activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
        )
        if noise:
            self.bias = np.concatenate(
                [
                    self.rng.normal(0.0, spec.force_bias, 3),
                    self.rng.normal(0.0, spec.torque_bias, 3),
                ]
            )
            self.sigma = np.array([spec.force_noise] * 3 + [spec.torque_noise] * 3)
        else:
            self.bias = np.zeros(6)
            self.sigma = np.zeros(6)
        self.t = 0.0
        self._vel: tuple[np.ndarray, np.ndarray] | None = None  # (linear, angular)
        self._prev_vel: tuple[np.ndarray, np.ndarray] | None = None
        # Let the ball settle before the first sample (on the ramp: roll down to its wall).
        self._physics(round((1.5 if spec.task == 'walls' else 0.2) * spec.physics_hz))

    # ------------------------------------------------------------------ frames
    def _box_frame(self) -> tuple[np.ndarray, np.ndarray]:
        ls = self.c.getLinkState(self.id, BOX_JOINT, computeForwardKinematics=1)
        return np.array(ls[4]), np.array(quat_to_matrix_f(ls[5]))

    def box_to_world(self, p) -> np.ndarray:
        o, R = self._box_frame()
        return o + R @ np.asarray(p)

    def ball_in_box(self) -> np.ndarray:
        o, R = self._box_frame()
        pos = np.array(self.c.getBasePositionAndOrientation(self.ball_id)[0])
        return R.T @ (pos - o)

    def is_out(self, ball: np.ndarray) -> bool:
        lim = np.array(self.spec.inner) / 2 + self.spec.wall + self.spec.ball_radius
        return bool(np.any(np.abs(ball) > lim))

    def gravity_in_box(self) -> np.ndarray:
        """The unit gravity direction in the box frame (where the ball is drawn to)."""
        _, R = self._box_frame()
        return R.T @ np.array([0.0, 0.0, -1.0])

    # ----------------------------------------------------------------- control
    def _hold(self) -> None:
        self.c.setJointMotorControlArray(
            self.id,
            ARM_JOINTS,
            pb.POSITION_CONTROL,
            targetPositions=self.q_target.tolist(),
            targetVelocities=self.command.tolist(),
            forces=JOINT_TORQUE_LIMITS.tolist(),
            positionGains=[0.3] * 7,
            velocityGains=[1.0] * 7,
        )

    def step(self, velocity_command) -> BallBoxSample:
        """Execute a joint velocity command for one sample period and read the sensor.

        The command is limited in velocity and acceleration (core.policy.limit_velocity)
        and the strategy joints are kept within their range around home; the other joints
        are held still whatever is commanded.
        """
        s = self.spec
        cmd = np.zeros(7)
        v = np.nan_to_num(np.asarray(velocity_command, dtype=float), nan=0.0)
        js = list(s.strategy_joints)
        cmd[js] = v[js]
        cmd = limit_velocity(self.command, cmd, s.velocity_limit, s.acceleration_limit, self.dt)
        # The range limit: no motion further out of it.
        lo, hi = self.home - s.joint_range, self.home + s.joint_range
        nxt = self.q_target + cmd * self.dt
        cmd = np.where((nxt < lo) | (nxt > hi), 0.0, cmd)
        self.command = cmd
        self.q_target = np.clip(self.q_target + cmd * self.dt, lo, hi)
        self._hold()
        self._physics(self.substeps)
        self.t += self.dt
        return self.read()

    def read(self) -> BallBoxSample:
        c = self.c
        js = c.getJointStates(self.id, ARM_JOINTS)
        q = np.array([j[0] for j in js])
        qd = np.array([j[1] for j in js])
        o, R_box = self._box_frame()
        hand = c.getLinkState(self.id, HAND_LINK, computeForwardKinematics=1)
        p_sensor = np.array(hand[4])
        f, m = self._box_on_hand(o, R_box, p_sensor)
        w = np.concatenate([f, m]) + self.bias + self.rng.normal(0.0, 1.0, 6) * self.sigma
        ball = self.ball_in_box()
        return BallBoxSample(
            t=self.t,
            force=w[:3],
            torque=w[3:],
            position=p_sensor,
            orientation=np.array(hand[5]),
            joint_position=q,
            joint_velocity=qd,
            command=self.command.copy(),
            ball=ball,
            out=self.is_out(ball),
        )

    def _physics(self, n: int) -> None:
        # The sensor averages over its sample period: accelerations from the box's velocity
        # at the start and the end of it (the position controller's velocity alternates
        # from one physics step to the next, which a one-step difference would alias), and
        # the ball's contact forces averaged over the period's physics steps (a resting
        # ball's contact force is not steady from one step to the next).
        self._prev_vel = self._vel
        f_sum, pxf_sum = np.zeros(3), np.zeros(3)
        for _ in range(n):
            self.c.stepSimulation()
            f, pxf = self._ball_contacts()
            f_sum += f
            pxf_sum += pxf
        self._contact = f_sum / n, pxf_sum / n
        ls = self.c.getLinkState(self.id, BOX_JOINT, computeLinkVelocity=1)
        self._vel = np.array(ls[6]), np.array(ls[7])  # centre of mass, world frame
        if self._prev_vel is None:
            self._prev_vel = self._vel
        self._span = n / self.spec.physics_hz

    def _ball_contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """The ball's force on the box and its moment about the world origin (world frame)."""
        f, pxf = np.zeros(3), np.zeros(3)
        for cp in self.c.getContactPoints(bodyA=self.id, bodyB=self.ball_id, linkIndexA=BOX_JOINT):
            # Normal force on A (the robot) along contactNormalOnB; friction as reported
            # acts on the body created first, the robot (docs/simulation.md, as in robot.py).
            fc = (
                cp[9] * np.asarray(cp[7])
                + cp[10] * np.asarray(cp[11])
                + cp[12] * np.asarray(cp[13])
            )
            f += fc
            pxf += np.cross(np.asarray(cp[5]), fc)
        return f, pxf

    def _box_on_hand(self, o, R_box, p_sensor) -> tuple[np.ndarray, np.ndarray]:
        """The wrench the box exerts on the hand (world frame, moments about the sensor):
        m (g - a_c) - (I alpha + omega x I omega) + the ball's contacts on the box."""
        s = self.spec
        h = self._span
        assert self._vel is not None and self._prev_vel is not None  # set by _physics
        a_c = (self._vel[0] - self._prev_vel[0]) / h
        omega = 0.5 * (self._vel[1] + self._prev_vel[1])
        alpha = (self._vel[1] - self._prev_vel[1]) / h
        inertia = R_box @ s.box_inertia @ R_box.T
        f = s.box_mass * (np.array([0.0, 0.0, -GRAVITY]) - a_c)
        m = np.cross(o - p_sensor, f) - (inertia @ alpha + np.cross(omega, inertia @ omega))
        fb, pxf = self._contact
        return f + fb, m + pxf - np.cross(p_sensor, fb)

    def close(self) -> None:
        with contextlib.suppress(pb.error):
            self.c.disconnect()
