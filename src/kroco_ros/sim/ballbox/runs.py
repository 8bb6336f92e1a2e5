"""Running the ball-in-box task with a controller (the scripted teacher, a learned policy,
random motion): one `Run` of sensor, joint and command samples, after taring the sensor."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import BallBox, BallBoxSample
from .spec import BallBoxSpec


@dataclass
class Run:
    """One run of the task: what the sensor, the joints and the commands did, per sample."""

    start: np.ndarray  # (2,) initial ball position in the box frame [m]
    t: np.ndarray  # (n,)
    wrench: np.ndarray  # (n, 6) raw sensor, base frame
    pose: np.ndarray  # (n, 7) sensor position and orientation x y z w, base frame
    joint_position: np.ndarray  # (n, 7)
    command: np.ndarray  # (n, 7) joint velocity commands executed
    ball: np.ndarray  # (n, 3) ground truth, box frame
    success: bool
    time_out: float  # [s] when the ball left the box (nan if it did not)
    tare: np.ndarray  # (6,) sensor reading with the empty box at home, before the ball


def run(
    spec: BallBoxSpec,
    start_xy,
    controller,
    seed: int = 0,
    time_cap: float = 60.0,
    after_out: float = 0.5,
    noise: bool = True,
) -> Run:
    """Run the task from `start_xy` with `controller(sample) -> (7,) joint velocities`,
    until the ball has been out for `after_out` seconds or `time_cap` has passed."""
    sim = BallBox(spec, start_xy, seed=seed, noise=noise)
    try:
        tare = _tare(sim)
        rows: list[BallBoxSample] = []
        sample = sim.read()
        start = getattr(controller, 'start', None)
        if start is not None:  # a controller that conditions the wrench needs the tare
            start(tare, sample.orientation)
        t_out = float('nan')
        while sample.t < time_cap:
            if sample.out and np.isnan(t_out):
                t_out = sample.t
            if not np.isnan(t_out) and sample.t - t_out >= after_out:
                break
            v = np.zeros(7) if sample.out else controller(sample)
            sample = sim.step(v)
            rows.append(sample)
    finally:
        sim.close()
    return Run(
        start=np.asarray(start_xy, dtype=float),
        t=np.array([r.t for r in rows]),
        wrench=np.array([np.concatenate([r.force, r.torque]) for r in rows]),
        pose=np.array([np.concatenate([r.position, r.orientation]) for r in rows]),
        joint_position=np.array([r.joint_position for r in rows]),
        command=np.array([r.command for r in rows]),
        ball=np.array([r.ball for r in rows]),
        success=not np.isnan(t_out),
        time_out=t_out,
        tare=tare,
    )


def tare_reading(spec: BallBoxSpec, start_xy, seed: int = 0) -> np.ndarray:
    """The tare of the scene's sensor with `seed` (its bias is the seed's): what `run`
    tares with, for a graph whose driver runs the same scene (cli/launch.py)."""
    sim = BallBox(spec, start_xy, seed=seed)
    try:
        return _tare(sim)
    finally:
        sim.close()


def _tare(sim: BallBox) -> np.ndarray:
    """The sensor's mean reading with the ball lifted out of the way (the empty box at
    home), as one tares a real sensor with its payload before the task."""
    c = sim.c
    pos, orn = c.getBasePositionAndOrientation(sim.ball_id)
    c.resetBasePositionAndOrientation(sim.ball_id, [0.0, 5.0, 0.0], orn)  # far off, falling
    n = max(1, round(0.25 * sim.spec.sample_hz))
    readings = []
    for _ in range(n):
        sim._physics(sim.substeps)  # contacts are those of the last step: step without the ball
        s = sim.read()
        readings.append(np.concatenate([s.force, s.torque]))
    c.resetBasePositionAndOrientation(sim.ball_id, pos, orn)
    c.resetBaseVelocity(sim.ball_id, [0, 0, 0], [0, 0, 0])
    sim._physics(round(0.1 * sim.spec.physics_hz))  # settled again before the first sample
    return np.mean(readings, axis=0)
