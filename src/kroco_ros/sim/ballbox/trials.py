"""The `walls` task's evaluation (issue 24 items 2-3, docs/policy.md): the learned policy
beside the baselines on the same scenes, repeated trials with noise in the ball's mass and
friction, success within 1x, 1.5x and 2x the teacher's median time, time and path length.

Baselines: the scripted teacher (it feels the conditioned wrench), random motion, the best
fixed open-loop tilt sequence (searched on the training scenes only), and the learned
policy blind: its force input replaced by zeros, or by another run's recording.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from kroco_ros.core.policy.force_policy import ForcePolicy, PolicyRunner

from . import walls
from .evaluation import INPUTS, PolicyController, as_demonstration, conditioning_of, train_policy
from .random_motion import RandomMotion
from .runs import Run, run
from .spec import BallBoxSpec
from .teacher import FeltTeacher

Scene = tuple[int, float, float]  # (hole wall, along, across), walls.start_xy's fractions
METHODS = ('teacher', 'policy', 'open-loop', 'zeros', 'replay', 'random')


def scene_run(spec: BallBoxSpec, scene: Scene, controller, seed: int, **kw) -> Run:
    """One run of `controller` in `scene` (spec: the scene's spec after noise)."""
    return run(spec, walls.start_xy(spec, scene[1], scene[2]), controller, seed=seed, **kw)


def noisy(spec: BallBoxSpec, scene: Scene, rng: np.random.Generator | None) -> BallBoxSpec:
    """The scene's spec; with `rng`, the ball's mass (5 % sd) and friction (0.3-0.5) drawn."""
    s = walls.scene(spec, scene[0])
    if rng is None:
        return s
    mass = s.ball_mass * float(np.clip(rng.normal(1.0, 0.05), 0.85, 1.15))
    return dataclasses.replace(s, ball_mass=mass, ball_friction=float(rng.uniform(0.3, 0.5)))


def teacher(spec: BallBoxSpec, seed: int) -> FeltTeacher:
    return FeltTeacher(spec, conditioning_of(spec), np.random.default_rng([seed, 1]))


def teach(spec: BallBoxSpec, per_scene: int = 2, seed: int = 0, scenes=walls.TRAINED) -> list[Run]:
    """`per_scene` felt-teacher demonstrations in each trained scene (walls.TRAINED), in
    order: scene by scene."""
    out = []
    for i, sc in enumerate(scenes):
        for k in range(per_scene):
            s = noisy(spec, sc, np.random.default_rng([seed, i, k]))
            out.append(scene_run(s, sc, teacher(s, seed + 1000 * k + i), seed + 1000 * k + i))
    return out


def train(
    spec: BallBoxSpec, runs: list[Run], n_states: int = 16, seed: int = 0, inputs=INPUTS
) -> ForcePolicy:
    """The policy of the `walls` task from `runs` (the conditioning: its box, any wall)."""
    return train_policy(walls.scene(spec, 0), runs, n_states=n_states, seed=seed, inputs=inputs)


class OpenLoop:
    """A fixed tilt sequence: waypoints (tilt of panda_joint6, of panda_joint7 from home
    [rad], how long [s]) reached one after the other by a P-controller on the joint
    positions, at the arm's own limits; it senses nothing but its own joints."""

    def __init__(self, spec: BallBoxSpec, waypoints, gain: float = 5.0):
        self.spec, self.gain = spec, gain
        self.waypoints = [tuple(map(float, w)) for w in waypoints]

    def __call__(self, sample) -> np.ndarray:
        ends = np.cumsum([w[2] for w in self.waypoints])
        k = min(int(np.searchsorted(ends, sample.t, side='right')), len(self.waypoints) - 1)
        j6, j7 = self.spec.strategy_joints
        tilt = sample.joint_position - np.array(self.spec.home)
        v = np.zeros(7)
        for j, target in ((j6, self.waypoints[k][0]), (j7, self.waypoints[k][1])):
            v[j] = self.gain * (target - tilt[j])
        return np.clip(v, -self.spec.velocity_limit, self.spec.velocity_limit)


def search_open_loop(
    spec: BallBoxSpec,
    teacher_time: dict[int, float],
    n_random: int = 40,
    n_local: int = 30,
    n_waypoints: int = 3,
    seed: int = 0,
    log=None,
) -> tuple[list[tuple], tuple[int, float]]:
    """The best fixed tilt sequence on the trained scenes only: random search, then a
    (1+1) evolution strategy around the best. Score: the trained scenes whose ball is out
    within 1.5x the teacher's median time there (`teacher_time`, by scene index), ties by
    the mean time (failures counted at the cap). Returns the waypoints and (score, time)."""
    rng = np.random.default_rng([seed, 99])
    r = spec.joint_range

    def draw():
        return np.column_stack(
            [rng.uniform(-r, r, (n_waypoints, 2)), rng.uniform(0.2, 1.2, n_waypoints)]
        )

    def score(wps):
        hits, times = 0, []
        for i, sc in enumerate(walls.TRAINED):
            cap = 1.5 * teacher_time[i]
            s = noisy(spec, sc, None)
            res = scene_run(s, sc, OpenLoop(s, wps), seed=i, time_cap=cap, after_out=0.0)
            hits += res.success
            times.append(res.time_out if res.success else cap)
        return hits, -float(np.mean(times))

    best = draw()
    best_s = score(best)
    step = 0.5
    for k in range(n_random + n_local):
        if k < n_random:
            cand = draw()
        else:  # around the best, the step shrinking when it does not pay
            cand = best + rng.normal(0, 1, best.shape) * step * np.array([r, r, 0.4])
            cand[:, :2] = np.clip(cand[:, :2], -r, r)
            cand[:, 2] = np.clip(cand[:, 2], 0.1, 2.0)
        s = score(cand)
        if s > best_s:
            best, best_s = cand, s
        elif k >= n_random:
            step = max(0.05, step * 0.9)
        if log:
            log(f'  open-loop search {k + 1}: best {best_s[0]}/{len(walls.TRAINED)}')
    return [tuple(w) for w in best], (best_s[0], -best_s[1])


class Blind(PolicyController):
    """The learned policy with its force input replaced: by zeros, or by a recording of
    another run's conditioned input (by time since the start; its last value after it).
    Its fit check is off: zero torque (the ball in the middle of the box) fits none of the
    states, and the policy would only stand still; blind, it acts on its model's output."""

    def __init__(self, policy: ForcePolicy, recording: tuple[np.ndarray, np.ndarray] | None):
        super().__init__(dataclasses.replace(policy, min_loglik=-np.inf))
        self.recording = recording

    def start(self, tare, orientation) -> None:
        self.runner = PolicyRunner(self.policy, tare, orientation, replace_input=self._input)

    def _input(self, t: float, x: np.ndarray) -> np.ndarray:
        if self.recording is None:
            return np.zeros_like(x)
        ts, xs = self.recording
        return xs[min(int(np.searchsorted(ts, t)), len(ts) - 1)]


def recording_of(policy: ForcePolicy, r: Run) -> tuple[np.ndarray, np.ndarray]:
    """A run's conditioned policy input over time, as the policy conditions it."""
    return r.t, policy.conditioning.apply(as_demonstration(r))[:, policy.input_index]


@dataclass
class Trial:
    method: str
    scene: int
    trial: int
    success: bool
    time: float  # [s] until the ball was out (nan if not within the cap)
    path: float  # [rad] the strategy joints' path length until then (or the cap)
    sim_time: float  # [s] simulated


def path_length(r: Run, joints) -> float:
    end = int(np.searchsorted(r.t, r.time_out)) + 1 if r.success else len(r.t)
    q = r.joint_position[:end, list(joints)]
    return float(np.sum(np.linalg.norm(np.diff(q, axis=0), axis=1))) if len(q) > 1 else 0.0


def controller(method: str, s: BallBoxSpec, policy, open_loop, recording, seed: int):
    if method == 'teacher':
        return teacher(s, seed)
    if method == 'policy':
        return PolicyController(policy)
    if method == 'open-loop':
        return OpenLoop(s, open_loop)
    if method in ('zeros', 'replay'):
        return Blind(policy, recording if method == 'replay' else None)
    if method == 'random':
        return RandomMotion(s, np.random.default_rng([seed, 2]))
    raise ValueError(method)


def one_trial(spec, scenes, method, i, k, policy, open_loop, recordings, cap, seed) -> Trial:
    """Trial `k` of `method` in scene `i`; its noise (ball mass, friction, sensor) is the
    same for every method."""
    sc = scenes[i]
    rs = seed * 7919 + 100 * i + k
    s = noisy(spec, sc, np.random.default_rng([rs, 5]))
    rec = recordings[(i + 1) % len(scenes)] if recordings else None  # another scene's run
    ctrl = controller(method, s, policy, open_loop, rec, rs)
    r = scene_run(s, sc, ctrl, rs, time_cap=cap, after_out=0.1)
    return Trial(method, i, k, r.success, r.time_out, path_length(r, s.strategy_joints), r.t[-1])


def summary(trials: list[Trial], methods=METHODS) -> list[dict]:
    """Per method: success within the cap and within 1x, 1.5x, 2x the teacher's median
    time in the same scene; time quantiles of the successes; median path length."""
    t_med = {}
    for i in {t.scene for t in trials}:
        ok = [t.time for t in trials if t.method == 'teacher' and t.scene == i and t.success]
        t_med[i] = float(np.median(ok)) if ok else float('nan')
    out = []
    for m in methods:
        sel = [t for t in trials if t.method == m]
        if not sel:
            continue
        n = len(sel)
        row = {'method': m, 'n': n, 'success': sum(t.success for t in sel) / n}
        for f in (1.0, 1.5, 2.0):
            row[f'within_{f:g}x'] = sum(t.success and t.time <= f * t_med[t.scene] for t in sel) / n
        times = [t.time for t in sel if t.success]
        q = np.quantile(times, [0.1, 0.5, 0.9]) if times else [np.nan] * 3
        row.update(t10=q[0], t50=q[1], t90=q[2], path=float(np.median([t.path for t in sel])))
        out.append(row)
    return out


def recordings(spec: BallBoxSpec, policy: ForcePolicy, scenes: list[Scene], seed: int) -> list:
    """The replay baseline's recordings: one teacher run in each scene (its own noise)."""
    out = []
    for i, sc in enumerate(scenes):
        s = noisy(spec, sc, np.random.default_rng([seed, i, 77]))
        out.append(recording_of(policy, scene_run(s, sc, teacher(s, i), i)))
    return out


def evaluate(
    spec: BallBoxSpec,
    policy: ForcePolicy,
    scenes: list[Scene],
    trials: int,
    cap: float,
    seed: int,
    open_loop=None,
    methods=METHODS,
) -> list[Trial]:
    """Every method `trials` times in each scene, in this process (the bench runs the same
    trials in a pool); 'open-loop' only with its waypoints."""
    methods = [m for m in methods if m != 'open-loop' or open_loop is not None]
    recs = recordings(spec, policy, scenes, seed) if 'replay' in methods else []
    return [
        one_trial(spec, scenes, m, i, k, policy, open_loop, recs, cap, seed)
        for m in methods
        for i in range(len(scenes))
        for k in range(trials)
    ]


LABELS = {
    'teacher': 'teacher (felt wrench)',
    'policy': 'learned policy',
    'open-loop': 'best open-loop (searched)',
    'zeros': 'policy, zero force input',
    'replay': "policy, another run's forces",
    'random': 'random motion',
}


def report_lines(rows: list[dict]) -> list[str]:
    """The table of `summary`'s rows and the goals (issue 24 item 2)."""
    head = f'{"method":32s} {"out":>5s} {"<=1x":>5s} {"<=1.5x":>6s} {"<=2x":>5s}'
    lines = [head + f' {"time p10/p50/p90 [s]":>21s} {"path [rad]":>10s}']
    for r in rows:
        lines.append(
            f'{LABELS[r["method"]]:32s} {r["success"]:5.0%} {r["within_1x"]:5.0%} '
            f'{r["within_1.5x"]:6.0%} {r["within_2x"]:5.0%} '
            f'{r["t10"]:6.2f} {r["t50"]:6.2f} {r["t90"]:6.2f} {r["path"]:10.2f}'
        )
    by = {r['method']: r for r in rows}
    p = by.get('policy')
    blind = [by[m]['within_1.5x'] for m in ('open-loop', 'zeros', 'replay', 'random') if m in by]
    if p is None or 'teacher' not in by:
        return lines
    goal = (
        f'goals: policy >= 95 % within 2x: {p["within_2x"]:.0%} '
        f'({"met" if p["within_2x"] >= 0.95 else "missed"}); >= 95 % within 1.5x: '
        f'{p["within_1.5x"]:.0%} ({"met" if p["within_1.5x"] >= 0.95 else "missed"})'
    )
    if blind:
        goal += (
            f'; open-loop and blind <= 50 % within 1.5x: at most {max(blind):.0%} '
            f'({"met" if max(blind) <= 0.5 else "missed"})'
        )
    return [*lines, goal]
