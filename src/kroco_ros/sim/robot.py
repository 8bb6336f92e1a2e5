"""The simulated Panda under kinesthetic teaching: torque control, Cartesian impedance
with force control along a surface normal, and a wrist force/torque sensor.

Everything the controller and the sensor hand out is in the robot's BASE frame (the
frame KROCO records in, paper Sec. IV-A). PyBullet's `calculateJacobian` is already in
the base frame (docs/simulation.md "Other PyBullet traps"); link states come in the world frame
and are rotated into the base frame here, so a base at any yaw stays stable.

The wrench is the sum of the contact forces the environment applies to the hand, the
fingers and the grasped tool (plus any force applied by script, e.g. a person's hand),
with moments about the wrist sensor point. That is what a wrist F/T sensor measures
after tool-weight compensation; PyBullet's joint F/T sensor mis-measures finger loads
(docs/simulation.md "Wrist force/torque").
"""

from __future__ import annotations

import functools
import hashlib
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet as pb
import pybullet_data

from kroco_ros.core.geometry import quat_conj, quat_mul_f, quat_to_matrix_f, rotvec_between

from .tools import Tool

ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
HAND_LINK = 8
TOOL_LINK = 12  # the tool, when the tool is part of the robot's model
FINGER_MAX_OPENING = 0.08  # [m] both fingers together
FINGER_SPEED = 0.05  # [m/s] per finger; closing in 20 ms gave 25-30 N spikes (docs/simulation.md)
FINGER_FORCE = 60.0  # [N] per finger (the Panda grasps with up to 70 N)
SENSOR_OFFSET = 0.0  # [m] along the hand's z axis: by default the sensor sits at the flange

JOINT_NAMES = tuple(f'panda_joint{i}' for i in range(1, 8)) + (
    'panda_finger_joint1',
    'panda_finger_joint2',
)

# A comfortable posture above the table, gripper pointing down: the null-space target.
Q_REST = np.array([0.0, 0.1, 0.0, -2.2, 0.0, 2.3, 0.785])


#: How far (m) the tool centre point may end from the pose `reset_pose` asks for before it
#: tries the IK again from the postures below (joints 2-7; joint 1 turns toward the pose).
IK_TOLERANCE = 1e-3
IK_SEEDS = (
    # The hand pointing forward: the elbow up, the wrist turned over (either way).
    (-0.75, 0.0, -2.4, -2.1, 3.0, 0.0),
    (-0.75, 0.0, -2.4, 2.1, 3.0, 0.0),
    (-0.3, 0.0, -2.1, -2.3, 2.9, 1.8),
    (-0.3, 0.0, -2.1, 2.3, 2.9, -1.8),
)
IK_RANDOM_SEEDS = 40


def _ik_seeds(yaw: float):
    """IK start postures after the rest one: IK_SEEDS turned to `yaw` (base), then random."""
    for seed in IK_SEEDS:
        yield [yaw, *seed]
    rng = np.random.default_rng(0)  # the same postures every time: reproducible
    lo = np.array([-2.8, -1.7, -2.8, -2.9, -2.8, 0.1, -2.8])
    hi = np.array([2.8, 1.7, 2.8, -0.2, 2.8, 3.6, 2.8])
    for _ in range(IK_RANDOM_SEEDS):
        q = rng.uniform(lo, hi)
        q[0] = yaw + rng.uniform(-0.5, 0.5)
        yield list(q)


@dataclass(frozen=True)
class Gains:
    """Cartesian impedance gains (docs/simulation.md "Robot": stable at 1 kHz 1500/70, 40/1)."""

    k_lin: float = 1500.0  # [N/m]
    d_lin: float = 70.0  # [Ns/m]
    k_rot: float = 40.0  # [Nm/rad]
    d_rot: float = 1.0  # [Nms/rad]
    k_null: float = 4.0  # [Nm/rad] posture in the null space
    d_null: float = 0.4  # [Nms/rad]

    @staticmethod
    def for_rate(physics_hz: float) -> Gains:
        if physics_hz >= 900:
            return Gains()
        # Measured stable at 240 Hz (docs/simulation.md); the wrist inertia is tiny, so the
        # rotational damping must shrink with the time step.
        return Gains(800.0, 40.0, 20.0, 0.3, 2.0, 0.2)


@dataclass
class Target:
    """What the teacher's hand asks of the tool centre point, in the base frame.

    With `push_dir` set, the motion along that unit direction is force-limited: the
    impedance spring pushes at most `push_force` newtons along it (force control along
    the surface normal); across it the pose is tracked stiffly.
    """

    position: np.ndarray
    orientation: np.ndarray  # x y z w
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    push_dir: np.ndarray | None = None
    push_force: float = 0.0
    feedforward: np.ndarray | None = None  # extra force [N] (base frame)
    opening: float | None = None  # finger distance [m]; None keeps it
    feedforward_moment: np.ndarray | None = None  # extra moment [Nm] (base frame)


@functools.cache
def robot_urdf(tool: Tool) -> str:
    """Path of a Panda URDF with `tool` fixed to the hand as one more link.

    A grasped tool rigidly held is part of the robot's model: the controller's gravity
    compensation then includes it exactly, and its contacts are the robot's contacts.
    """
    fixed = tool.shape != 'none' and not tool.loose  # a loose part is a body of its own
    return panda_urdf(tool.urdf_link('panda_hand') if fixed else '', tool.name)


@functools.cache
def panda_urdf(extra: str, name: str) -> str:
    """Path of the Panda URDF with the URDF text `extra` (links, joints) added to it."""
    src = Path(pybullet_data.getDataPath()) / 'franka_panda' / 'panda.urdf'
    text = src.read_text()
    text = text.replace('package://meshes/', str(src.parent / 'meshes') + '/')
    if extra:
        text = text.replace('</robot>', extra + '\n</robot>')
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    out = Path(tempfile.gettempdir()) / f'kroco_sim_panda_{name}_{digest}.urdf'
    if not out.exists():
        tmp = out.with_suffix(f'.{id(text)}.tmp')
        tmp.write_text(text)
        tmp.replace(out)
    return str(out)


class Panda:
    """One Panda in one PyBullet client, torque-controlled, with its wrist sensor."""

    def __init__(
        self,
        client,
        tool: Tool,
        base_yaw: float,
        q_start: np.ndarray,
        physics_hz: float,
        opening: float | None = None,
        base_height: float = 0.0,
        sensor_offset: float = SENSOR_OFFSET,
    ):
        self.c = client
        self.tool = tool
        self.gains = Gains.for_rate(physics_hz)
        self.base_yaw = float(base_yaw)
        self.base_orn = np.array(pb.getQuaternionFromEuler((0.0, 0.0, self.base_yaw)))
        self.R_base = np.array(quat_to_matrix_f(self.base_orn))  # world <- base
        self._RT = self.R_base.T  # base <- world (the same transposed view every step)
        self._base_inv = tuple(quat_conj(self.base_orn).tolist())  # base <- world, floats
        # The base stands on a pedestal above (or below) the table top.
        self.base_pos = np.array([0.0, 0.0, float(base_height)])
        # Where the moments are measured about, along the hand's z axis from the flange
        # (negative: an adapter or the sensor's own height between flange and hand).
        self.sensor_offset = float(sensor_offset)
        self.id = client.loadURDF(
            robot_urdf(tool), self.base_pos.tolist(), self.base_orn.tolist(), useFixedBase=True
        )
        n = client.getNumJoints(self.id)
        self.has_tool_link = n > TOOL_LINK
        self.sensed_links = {HAND_LINK, *FINGER_JOINTS} | (
            {TOOL_LINK} if self.has_tool_link else set()
        )
        for j in range(-1, n):
            # Zero link damping: gravity compensation is then exact (docs/simulation.md).
            client.changeDynamics(self.id, j, linearDamping=0.0, angularDamping=0.0)
        for j in (*FINGER_JOINTS, *((TOOL_LINK,) if self.has_tool_link else ())):
            client.changeDynamics(
                self.id, j, lateralFriction=1.0, contactStiffness=3.0e4, contactDamping=300.0
            )
        self.movable = ARM_JOINTS + FINGER_JOINTS
        for i, q in zip(ARM_JOINTS, q_start):
            client.resetJointState(self.id, i, float(q))
        self.finger_force = FINGER_FORCE  # [N] per finger: how hard they close
        self.opening_cmd = tool.grip_opening if opening is None else opening
        for i in FINGER_JOINTS:
            client.resetJointState(self.id, i, self.opening_cmd / 2)
        # Torque control: the default velocity motors must be switched off first.
        client.setJointMotorControlArray(self.id, ARM_JOINTS, pb.VELOCITY_CONTROL, forces=[0.0] * 7)
        self._set_fingers(self.opening_cmd)
        # The tool centre point in the hand's centre-of-mass frame (calculateJacobian's frame).
        ls = client.getLinkState(self.id, HAND_LINK)
        inv_pos, inv_orn = pb.invertTransform(ls[2], ls[3])
        self.tcp_in_com = np.array(
            pb.multiplyTransforms(inv_pos, inv_orn, [0, 0, tool.tcp_offset], [0, 0, 0, 1])[0]
        )
        self._tcp_in_com = self.tcp_in_com.tolist()
        self.zeros9 = [0.0] * len(self.movable)
        # The per-step calls bound to this client once (the client wrapper's attribute
        # lookup costs more than some of the calls themselves).
        cid = client._client
        self._joint_states = functools.partial(pb.getJointStates, physicsClientId=cid)
        self._link_state = functools.partial(pb.getLinkState, physicsClientId=cid)
        self._jacobian = functools.partial(pb.calculateJacobian, physicsClientId=cid)
        self._inverse_dynamics = functools.partial(pb.calculateInverseDynamics, physicsClientId=cid)
        self._set_torques = functools.partial(pb.setJointMotorControlArray, physicsClientId=cid)
        self.torque = np.zeros(len(self.movable))
        # The Cartesian wrench the impedance spring last applied at the TCP (force, moment;
        # base frame). The spring stands for the teacher's hand: in kinesthetic teaching
        # this is the hand's wrench on the robot (sim/teaching/real_arm.py, JointTorqueEstimate).
        self.command_wrench = np.zeros(6)
        # A payload's weight carried at the TCP (force, moment; base frame), e.g. a loose
        # part held in the fingers (sim/teaching/parts.py); None: nothing beyond the model.
        self.payload: np.ndarray | None = None
        self.q = np.zeros(len(self.movable))
        self.qd = np.zeros(len(self.movable))
        self.update_state()

    # ------------------------------------------------------------------ state
    def to_base(self, v_world) -> np.ndarray:
        """A vector (force, moment, direction) in the base frame."""
        return self._RT @ np.asarray(v_world)

    def point_to_base(self, p_world) -> np.ndarray:
        return self._RT @ (np.asarray(p_world) - self.base_pos)

    def orn_to_base(self, q_world) -> np.ndarray:
        # Plain floats: the same arithmetic as on numpy's scalars, a fraction of the cost.
        return np.array(quat_mul_f(self._base_inv, np.asarray(q_world, dtype=float).tolist()))

    def update_state(self) -> None:
        """Joints, hand, TCP pose, Jacobian and twist, read every physics step (quaternion
        maths on PyBullet's plain floats: numpy's scalars give the same bits, slower)."""
        js = self._joint_states(self.id, self.movable)
        q = [s[0] for s in js]
        qd = [s[1] for s in js]
        self.q, self.qd = np.array(q), np.array(qd)
        ls = self._link_state(self.id, HAND_LINK)
        orn = ls[5]
        self.hand_pos_w = np.array(ls[4])
        self.hand_orn_w = np.array(orn)
        R = np.array(quat_to_matrix_f(orn))
        self.hand_R_w = R
        self.tcp_pos_w = self.hand_pos_w + R[:, 2] * self.tool.tcp_offset
        self.tcp_pos = self._RT @ (self.tcp_pos_w - self.base_pos)
        self.tcp_orn = np.array(quat_mul_f(self._base_inv, orn))
        jl, ja = self._jacobian(self.id, HAND_LINK, self._tcp_in_com, q, qd, self.zeros9)
        # The arm's 7 columns (not the fingers'), one C-ordered (6, 7) array: base frame.
        self.J = J = np.array(jl + ja)[:, :7].copy()
        v = J @ self.qd[:7]
        self.tcp_vel, self.tcp_omega = v[:3], v[3:]
        self._q_list, self._qd_list = q, qd

    @property
    def sensor_pos_w(self) -> np.ndarray:
        return self.hand_pos_w + self.hand_R_w[:, 2] * self.sensor_offset

    @property
    def opening(self) -> float:
        return float(self.q[7] + self.q[8])

    @property
    def finger_speed(self) -> float:
        return float(abs(self.qd[7]) + abs(self.qd[8]))

    def target_to_base(self, t: Target) -> Target:
        """A target given in the world (table) frame, in the base frame."""
        RT = self._RT
        return Target(
            RT @ (t.position - self.base_pos),
            self.orn_to_base(t.orientation),
            RT @ t.velocity,
            RT @ t.angular_velocity,
            None if t.push_dir is None else RT @ t.push_dir,
            t.push_force,
            None if t.feedforward is None else RT @ t.feedforward,
            t.opening,
            None if t.feedforward_moment is None else RT @ t.feedforward_moment,
        )

    def reset_pose(self, tcp_pos_w, orn_w, velocity_w=None, omega_w=None) -> None:
        """Put the arm with its tool centre point at a world pose (by IK), at rest or
        moving with the given world velocities."""
        c = self.c
        R = np.array(quat_to_matrix_f(orn_w))
        hand = np.asarray(tcp_pos_w) - R[:, 2] * self.tool.tcp_offset
        q = self._solve_ik(hand, orn_w, list(Q_REST))
        err = float(np.linalg.norm(self.tcp_pos_w - np.asarray(tcp_pos_w)))
        if err > IK_TOLERANCE:
            # PyBullet's IK, started from the rest posture (the hand pointing down), stalls
            # on poses far from it (the hand pointing forward at a wall): start it again
            # from postures nearer those, and keep the best.
            yaw = float(np.arctan2(*self.point_to_base(tcp_pos_w)[1::-1]))
            best = (err, q)
            for seed in _ik_seeds(yaw):
                q = self._solve_ik(hand, orn_w, seed)
                err = float(np.linalg.norm(self.tcp_pos_w - np.asarray(tcp_pos_w)))
                if err < best[0]:
                    best = (err, q)
                if err <= IK_TOLERANCE:
                    break
            q = best[1]
            for i, v in zip(ARM_JOINTS, q):
                c.resetJointState(self.id, i, v)
            self.update_state()
        if velocity_w is not None:
            twist = np.concatenate([self.to_base(velocity_w), self.to_base(omega_w)])
            qd = np.linalg.pinv(self.J) @ twist
            for i, v, w in zip(ARM_JOINTS, q, qd):
                c.resetJointState(self.id, i, v, float(w))
            self.update_state()

    def _solve_ik(self, hand: np.ndarray, orn_w, q: list) -> list:
        """PyBullet's IK for the hand at a world pose from posture q (rest pose and start),
        refined four times; the arm is left there."""
        c = self.c
        lo = [-2.9, -1.76, -2.9, -3.0, -2.9, 0.0, -2.9]
        hi = [2.9, 1.76, 2.9, -0.1, 2.9, 3.7, 2.9]
        for i, v in zip(ARM_JOINTS, q):
            c.resetJointState(self.id, i, v)
        for _ in range(4):
            sol = c.calculateInverseKinematics(
                self.id,
                HAND_LINK,
                hand.tolist(),
                list(orn_w),
                lowerLimits=lo + [0, 0],
                upperLimits=hi + [0.04, 0.04],
                jointRanges=[b - a for a, b in zip(lo, hi)] + [0.04] * 2,
                restPoses=q + [self.opening_cmd / 2] * 2,
                maxNumIterations=200,
                residualThreshold=1e-6,
            )
            q = list(sol[:7])
            for i, v in zip(ARM_JOINTS, q):
                c.resetJointState(self.id, i, v)
        self.update_state()
        return q

    # ---------------------------------------------------------------- control
    def control(self, target: Target) -> None:
        """One torque-control step toward `target` (call after `update_state`)."""
        g = self.gains
        e = target.position - self.tcp_pos
        dv = target.velocity - self.tcp_vel
        if target.push_dir is not None:
            n = target.push_dir
            en = float(e @ n)
            # No velocity feedforward along n: it would add to the pushing force.
            dv = dv - float(target.velocity @ n) * n
            # Force control along n: the spring may push with at most push_force.
            f_lin = g.k_lin * (e - en * n) + min(target.push_force, g.k_lin * en) * n
        else:
            f_lin = g.k_lin * e
        f_lin = f_lin + g.d_lin * dv
        if target.feedforward is not None:
            f_lin = f_lin + target.feedforward
        f_rot = g.k_rot * rotvec_between(self.tcp_orn, target.orientation) + g.d_rot * (
            target.angular_velocity - self.tcp_omega
        )
        if target.feedforward_moment is not None:
            f_rot = f_rot + target.feedforward_moment
        J = self.J
        self.command_wrench = np.concatenate([f_lin, f_rot])
        tau = J.T @ self.command_wrench
        if self.payload is not None:
            tau = tau + J.T @ self.payload
        # Posture in the null space of the task (keeps the redundant elbow in place):
        # (I - J^T (J J^T)^-1 J) tau_null, damped a little near singularities.
        tau_null = g.k_null * (Q_REST - self.q[:7]) - g.d_null * self.qd[:7]
        JJt = J @ J.T
        JJt.flat[::7] += 1e-6  # its diagonal (a slice: a fraction of fancy indexing's cost)
        tau = tau + tau_null - J.T @ np.linalg.solve(JJt, J @ tau_null)
        # Gravity and Coriolis of the arm with its tool, from the simulator's own model.
        comp = self._inverse_dynamics(self.id, self._q_list, self._qd_list, self.zeros9)
        tau = tau + np.asarray(comp[:7])
        self.torque[:7] = tau
        self._set_torques(self.id, ARM_JOINTS, pb.TORQUE_CONTROL, forces=tau.tolist())
        if target.opening is not None and target.opening != self.opening_cmd:
            self.opening_cmd = target.opening
            self._set_fingers(target.opening)

    def _set_fingers(self, opening: float) -> None:
        w = float(np.clip(opening, 0.0, FINGER_MAX_OPENING)) / 2
        # Speed-limited position control of both fingers (the mimic tag is ignored).
        for j in FINGER_JOINTS:
            self.c.setJointMotorControl2(
                self.id,
                j,
                pb.POSITION_CONTROL,
                targetPosition=w,
                force=self.finger_force,
                maxVelocity=FINGER_SPEED,
            )

    def joint_efforts(self) -> np.ndarray:
        out = self.torque.copy()
        out[7:] = [s[3] for s in self.c.getJointStates(self.id, FINGER_JOINTS)]
        return out

    # ----------------------------------------------------------------- sensing
    def contact_wrench(
        self, extra: Sequence[tuple[np.ndarray, np.ndarray]] = (), held: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """External wrench on hand, fingers and tool: (force, moment about the sensor
        point, both in the base frame, and whether any contact exists).

        `extra` are (force, point) pairs in the world frame applied by script
        (applyExternalForce), which contact sums cannot see. `held`: a body in the fingers
        (a loose part) whose contacts are sensed but are no contacts with the environment.
        """
        fx = fy = fz = mx = my = mz = 0.0
        ox, oy, oz = (float(v) for v in self.sensor_pos_w)
        touching = False
        for cp in self.c.getContactPoints(bodyA=self.id):
            if cp[3] not in self.sensed_links or cp[2] == self.id:
                continue
            # The normal force acts on A (this robot) along contactNormalOnB. The two
            # friction forces are reported as acting on whichever body was created first
            # (docs/simulation.md): the robot always is, so they act on A as reported.
            # (Not on a compound shape's contacts: environments.check_plain_shapes.)
            nb, fn, f1, d1, f2, d2 = cp[7], cp[9], cp[10], cp[11], cp[12], cp[13]
            gx = fn * nb[0] + f1 * d1[0] + f2 * d2[0]
            gy = fn * nb[1] + f1 * d1[1] + f2 * d2[1]
            gz = fn * nb[2] + f1 * d1[2] + f2 * d2[2]
            if fn > 0.0 and cp[2] != held:
                touching = True
            fx, fy, fz = fx + gx, fy + gy, fz + gz
            # m += r x f in plain floats, as numpy's cross computes it (the same bits,
            # at a fraction of its cost per call).
            p = cp[5]
            rx, ry, rz = p[0] - ox, p[1] - oy, p[2] - oz
            mx, my, mz = (
                mx + (ry * gz - rz * gy),
                my + (rz * gx - rx * gz),
                mz + (rx * gy - ry * gx),
            )
        f = np.array([fx, fy, fz])
        m = np.array([mx, my, mz])
        origin = self.sensor_pos_w
        for fe, pe in extra:
            f += fe
            m += np.cross(np.asarray(pe) - origin, fe)
        return self.to_base(f), self.to_base(m), touching
