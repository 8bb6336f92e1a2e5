"""The force policy in the ball-in-box scene, in-process and faster than real time:
demonstrations by the scripted teacher, training, and the paper's Fig. 6 measures
(success and time from trained and untrained ball positions for teacher, learned policy
and random motion; MSE between the teacher's and the robot's joint trajectories)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kroco_ros.core.conditioning import Payload
from kroco_ros.core.policy.force_policy import (
    Conditioning,
    Demonstration,
    ForcePolicy,
    PolicyRunner,
    train,
)

from ..world import GRAVITY
from .random_motion import RandomMotion
from .runs import Run, run
from .scene import R_HAND_BOX
from .spec import BallBoxSpec
from .teacher import demonstrate

INPUTS = ('torque.x', 'torque.y')  # what the MI ranking selects (paper Sec. 3)


def payload_of(spec: BallBoxSpec) -> Payload:
    """The box as the compensation knows it (its CAD model: mass, centre of mass), under
    the simulator's gravity."""
    return Payload(mass=spec.box_mass, com=tuple(spec.box_com), gravity=(0.0, 0.0, -GRAVITY))


def inertia_of(spec: BallBoxSpec) -> np.ndarray:
    """The box's inertia about its centre of mass in the sensor (hand) frame."""
    return R_HAND_BOX @ spec.box_inertia @ R_HAND_BOX.T


def conditioning_of(spec: BallBoxSpec, dynamic: bool = True) -> Conditioning:
    return Conditioning(
        payload_of(spec), inertia_of(spec), cutoff_hz=5.0, rate_hz=spec.sample_hz, dynamic=dynamic
    )


def as_demonstration(r: Run) -> Demonstration:
    return Demonstration(r.t, r.wrench, r.pose, r.joint_position, r.command, r.tare)


def teach(spec: BallBoxSpec, per_start: int = 3, seed: int = 0) -> list[Run]:
    """`per_start` demonstrations from every trained start position."""
    runs = []
    for i, st in enumerate(spec.trained_starts):
        for k in range(per_start):
            runs.append(demonstrate(spec, spec.start_xy(st), seed=seed + 1000 * k + i))
    return runs


class PolicyController:
    """The learned policy as the scene's controller (sensor sample in, velocities out)."""

    def __init__(self, policy: ForcePolicy):
        self.policy = policy
        self.runner: PolicyRunner | None = None  # made by start, at each run's start

    def start(self, tare, orientation) -> None:
        self.runner = PolicyRunner(self.policy, tare, orientation)

    def __call__(self, s) -> np.ndarray:
        assert self.runner is not None, 'start() the controller first'
        pose = np.concatenate([s.position, s.orientation])
        return self.runner.step(s.t, np.concatenate([s.force, s.torque]), pose)


def random_starts(spec: BallBoxSpec, n: int, seed: int) -> list[np.ndarray]:
    """Untrained start positions anywhere the ball fits, away from the hole's mouth."""
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while len(out) < n:
        f = rng.uniform(-0.95, 0.95, 2)
        if f[0] > 0.6 and f[1] > 0.4:
            continue  # at the hole already: the ball would fall out by itself
        out.append(spec.start_xy(f))
    return out


@dataclass
class Outcome:
    method: str
    start: np.ndarray
    trained: bool
    success: bool
    time: float  # [s] to get the ball out (nan if not within the cap)
    run: Run


def evaluate(
    spec: BallBoxSpec,
    policy: ForcePolicy,
    n_random: int = 50,
    time_cap: float = 60.0,
    seed: int = 7,
    methods: tuple[str, ...] = ('teacher', 'policy', 'random'),
) -> list[Outcome]:
    starts = [(spec.start_xy(s), True) for s in spec.trained_starts]
    starts += [(s, False) for s in random_starts(spec, n_random, seed)]
    out = []
    for i, (st, trained) in enumerate(starts):
        for m in methods:
            rs = seed * 7919 + i
            if m == 'teacher':
                r = demonstrate(spec, st, seed=rs, time_cap=time_cap)
            elif m == 'policy':
                r = run(spec, st, PolicyController(policy), seed=rs, time_cap=time_cap)
            else:
                ctrl = RandomMotion(spec, np.random.default_rng([rs, 2]))
                r = run(spec, st, ctrl, seed=rs, time_cap=time_cap)
            out.append(Outcome(m, st, trained, r.success, r.time_out, r))
    return out


def trajectory_mse(a: Run, b: Run, joints, n: int = 100) -> float:
    """MSE between two runs' joint trajectories [rad^2], each resampled on its own
    normalised time 0..1 (start to the ball leaving the box, or to the end if it did not):
    the runs differ in length, so they are compared phase by phase."""

    def norm(r: Run) -> np.ndarray:
        end = r.time_out if r.success else r.t[-1]
        k = max(2, int(np.searchsorted(r.t, end)) + 1)
        u = (r.t[:k] - r.t[0]) / max(r.t[k - 1] - r.t[0], 1e-9)
        g = np.linspace(0, 1, n)
        return np.stack([np.interp(g, u, r.joint_position[:k, j]) for j in joints], axis=1)

    return float(np.mean((norm(a) - norm(b)) ** 2))


def train_policy(
    spec: BallBoxSpec, runs: list[Run], n_states: int = 4, seed: int = 0, inputs=INPUTS
):
    return train(
        [as_demonstration(r) for r in runs],
        conditioning_of(spec),
        inputs,
        spec.strategy_joints,
        n_states=n_states,
        velocity_limit=spec.velocity_limit,
        acceleration_limit=spec.acceleration_limit,
        seed=seed,
    )


def report(res: list[Outcome], spec: BallBoxSpec) -> list[str]:
    """The Fig. 6 measures as printable lines: success and mean time per method and kind of
    start, the policy/teacher time ratio, the trajectory MSE."""
    lines = [f'{"method":8s} {"starts":9s} {"success":>8s} {"mean time [s]":>14s}']
    means = {}
    for trained in (True, False):
        for m in ('teacher', 'policy', 'random'):
            sel = [o for o in res if o.method == m and o.trained == trained]
            if not sel:
                continue
            ok = [o.time for o in sel if o.success]
            means[m, trained] = float(np.mean(ok)) if ok else float('nan')
            kind = 'trained' if trained else 'untrained'
            lines.append(f'{m:8s} {kind:9s} {len(ok):>3d}/{len(sel):<4d} {means[m, trained]:14.2f}')
    for trained in (True, False):
        if ('policy', trained) in means and ('teacher', trained) in means:
            ratio = means['policy', trained] / means['teacher', trained]
            kind = 'trained' if trained else 'untrained'
            lines.append(f'policy/teacher mean time ({kind}): {ratio:.2f}')
    by_start: dict[int, dict[str, Outcome]] = {}
    for o in res:
        by_start.setdefault(id(o.start), {})[o.method] = o
    mses = [
        trajectory_mse(d['teacher'].run, d['policy'].run, spec.strategy_joints)
        for d in by_start.values()
        if 'teacher' in d and 'policy' in d
    ]
    if mses:
        lines.append(
            f'joint trajectory MSE teacher vs policy (normalised time): median '
            f'{np.median(mses):.4f} rad^2, p90 {np.quantile(mses, 0.9):.4f} rad^2'
        )
    return lines


def start_label(start, spec: BallBoxSpec) -> str:
    """A start position as fractions of the free half-width, e.g. '(-0.8, 0.0)'."""
    fx, fy = np.asarray(start, dtype=float) / spec.free_half
    return f'({fx:.1f}, {fy:.1f})'


def plot_torques(conditioned: list[np.ndarray], labels: list[str], path) -> None:
    """Fig. 3-like: conditioned torque x against torque y, coloured by initial position."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4.5))
    cmap = plt.get_cmap('tab10')
    keys = list(dict.fromkeys(labels))
    seen = set()
    for c, lab in zip(conditioned, labels):
        i = keys.index(lab)
        ax.plot(c[:, 3], c[:, 4], '.', ms=2, color=cmap(i % 10), label=None if lab in seen else lab)
        seen.add(lab)
    ax.set_xlabel('torque x [Nm]')
    ax.set_ylabel('torque y [Nm]')
    ax.set_title('Conditioned wrist torques, by initial ball position')
    ax.legend(fontsize=6, markerscale=4, title='start (fraction)', title_fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_times(res: list[Outcome], spec: BallBoxSpec, path) -> None:
    """Fig. 6-like: time to get the ball out from each trained start, per method."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    w = 0.27
    for j, m in enumerate(('teacher', 'policy', 'random')):
        ts = [o.time if o.success else np.nan for o in res if o.method == m and o.trained]
        if ts:
            ax.bar(np.arange(len(ts)) + (j - 1) * w, ts, w, label=m)
    ax.set_xticks(range(len(spec.trained_starts)))
    ax.set_xticklabels([str(s) for s in spec.trained_starts], fontsize=6)
    ax.set_ylabel('time to get the ball out [s]')
    ax.set_xlabel('trained initial ball position (fraction of the free half-width)')
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_reproduction(res: list[Outcome], spec: BallBoxSpec, path, index: int = 0) -> None:
    """Fig. 5-like: for one trained start, the teacher's and the policy's torques, strategy
    joint positions and joint velocities over time."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    trained = [o for o in res if o.trained]
    starts = list(dict.fromkeys(id(o.start) for o in trained))
    pick = {o.method: o for o in trained if id(o.start) == starts[index]}
    fig, axes = plt.subplots(3, 2, figsize=(8, 6), sharex=True)
    for m, style in (('teacher', '-'), ('policy', '--')):
        if m not in pick:
            continue
        r = pick[m].run
        for col, j in enumerate(spec.strategy_joints):
            k = 3 + col
            axes[0, col].plot(r.t, r.wrench[:, k], style, label=m)
            axes[1, col].plot(r.t, r.joint_position[:, j] - spec.home[j], style, label=m)
            axes[2, col].plot(r.t, r.command[:, j], style, label=m)
    for col, j in enumerate(spec.strategy_joints):
        axes[0, col].set_ylabel(f'raw torque {"xy"[col]} [Nm]')
        axes[1, col].set_ylabel(f'q{j + 1} - home [rad]')
        axes[2, col].set_ylabel(f'dq{j + 1} command [rad/s]')
        axes[2, col].set_xlabel('time [s]')
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f'Teacher and policy from start {start_label(pick["teacher"].start, spec)}')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_states(policy: ForcePolicy, demos: list[Demonstration], path, example: int = 0) -> None:
    """Fig. 4-like: the HMM's states over the input space (the selected torques) and the
    output space (the commanded joint velocities), each state's Gaussian as its 2-sigma
    ellipse over the training samples, and the states over time: the forward variable
    on the input marginals (what weights eq. 2 online) along demonstration `example`."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    from kroco_ros.core.policy.hmm import forward, state_loglik

    hmm, n_in, joints = policy.hmm, len(policy.inputs), list(policy.joints)
    T = [policy.conditioning.apply(d)[:, policy.input_index] for d in demos]
    W = [d.command[:, joints] for d in demos]
    cmap = plt.get_cmap('tab10')
    fig = plt.figure(figsize=(9, 6.5))
    ax_in, ax_out = fig.add_subplot(2, 2, 1), fig.add_subplot(2, 2, 2)
    ax_t = fig.add_subplot(2, 1, 2)

    def ellipses(ax, dims):
        for i in range(hmm.n_states):
            cov = hmm.covs[i][np.ix_(dims, dims)]
            vals, vecs = np.linalg.eigh(cov)
            angle = np.degrees(np.arctan2(vecs[1, -1], vecs[0, -1]))
            w, h = 4 * np.sqrt(np.maximum(vals[::-1], 0))  # 2 sigma each way
            ax.add_patch(
                Ellipse(hmm.means[i, dims], w, h, angle=angle, fc=cmap(i), ec='k', alpha=0.45)
            )
            ax.annotate(str(i + 1), hmm.means[i, dims], ha='center', va='center', fontsize=8)

    names = [n.replace('torque.', 'T') for n in policy.inputs]
    if n_in >= 2:
        ax_in.plot(*np.concatenate(T)[:, :2].T, '.', ms=1, color='0.6')
        ellipses(ax_in, [0, 1])
        ax_in.set_xlabel(f'{names[0]} [Nm]')
        ax_in.set_ylabel(f'{names[1]} [Nm]')
    ax_in.set_title('input space (conditioned torques)', fontsize=9)
    if len(joints) >= 2:
        ax_out.plot(*np.concatenate(W)[:, :2].T, '.', ms=1, color='0.6')
        ellipses(ax_out, [n_in, n_in + 1])
        ax_out.set_xlabel(f'dq{joints[0] + 1} [rad/s]')
        ax_out.set_ylabel(f'dq{joints[1] + 1} [rad/s]')
    ax_out.set_title('output space (joint velocity commands)', fontsize=9)
    d = demos[example]
    S_in = hmm.covs[:, :n_in, :n_in]
    alphas, _ = forward(state_loglik(T[example], hmm.means[:, :n_in], S_in), hmm.A, hmm.pi)
    ax_t.stackplot(
        d.t, alphas.T, colors=[cmap(i) for i in range(hmm.n_states)], alpha=0.6,
        labels=[f'state {i + 1}' for i in range(hmm.n_states)],
    )  # fmt: skip
    ax_t.set_ylim(0, 1)
    ax_t.set_xlabel('time [s]')
    ax_t.set_ylabel('forward variable (input marginals)')
    ax_t.set_title(f'states over time, demonstration {example + 1}', fontsize=9)
    tw = ax_t.twinx()
    for k, j in enumerate(joints[:2]):
        tw.plot(d.t, W[example][:, k], ('k-', 'k--')[k], lw=1, label=f'dq{j + 1} taught')
    tw.set_ylabel('joint velocity command [rad/s]')
    ax_t.legend(fontsize=6, loc='upper left')
    tw.legend(fontsize=6, loc='upper right')
    fig.suptitle(f'{hmm.n_states}-state ergodic HMM of the ball-in-box policy', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
