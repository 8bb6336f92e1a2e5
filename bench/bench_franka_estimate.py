#!/usr/bin/env python3
"""What franka's joint-torque wrench estimate does to recognition, measured in simulation.

`external_wrench_in_base_frame` (profile franka) is libfranka's external wrench estimated
from the joint torques: it holds the teacher's guiding hand as well as the contacts. Here
the simulated arm is taught as always; beside the wrist sensor's clean wrench (what the
default model was trained on) each sample also gets the estimate a Franka would publish
(sim/teaching/real_arm.py `JointTorqueEstimate`: the contact wrench moved to the TCP, plus the
hand's wrench, which is the impedance controller's effort toward the teacher's targets,
plus white noise). Both streams go through the real-timing join (the estimate's moments
moved back to the simulated sensor point with `moment_point`) and the default model.

Printed per stream and thresholds: the windows cut, those in free motion (overlapping no
demonstrated contact), and the demonstrations recognised (the window overlapping the
contact most carries the demonstrated skill) and those labelled as on the clean stream;
and the wrench's median size in contact and in free motion. The clean wrench with its
moments about the TCP instead of the simulated sensor point shows what the moment
reference point is worth. Asserts nothing. About 2-6 minutes of simulation for the
default 3 per skill on 2 shared cores.

    .venv/bin/python bench/bench_franka_estimate.py [--per-skill 3] [--noise 0.5]
"""

from __future__ import annotations

import argparse

import numpy as np
from machine import describe

from kroco_ros.cli.calibrate import FLOOR_PERCENTILE
from kroco_ros.core.conditioning import Conditioner, ConditioningParams
from kroco_ros.core.recognition.join import JoinParams
from kroco_ros.core.recognition.model import SkillModel, default_model_path
from kroco_ros.core.recognition.scoring import Annotation, Interval, most_overlapping, overlap
from kroco_ros.core.recognition.segmentation import SegmentationParams
from kroco_ros.core.recognition.stream import StreamSegmenter
from kroco_ros.core.samples import Samples
from kroco_ros.core.skills import SKILLS
from kroco_ros.sim.teaching.real_arm import JointTorqueEstimate
from kroco_ros.sim.teaching.session import Demonstration

RATE = 250.0
FREE_MARGIN_S = 0.5  # free motion: this far from the demonstrated contact, as kroco calibrate
CALIBRATE_MARGIN = 1.5  # kroco calibrate's default margin over the noise floor


def simulate(per_skill: int, noise: float, seed: int):
    """Per demonstration: skill, samples, the streams (clean and estimates: f, m), the
    moment point and the annotation (the demonstrated contact)."""
    estimates = {
        'estimate (hand + noise)': JointTorqueEstimate(force_noise=noise, torque_noise=noise / 10),
        'estimate without the hand': JointTorqueEstimate(
            hand=False, force_noise=noise, torque_noise=noise / 10
        ),
        # the clean wrench with its moments left at the TCP (no moment_point): what the
        # model sees from a driver that gives them there, unmoved
        'clean, moments at the TCP': JointTorqueEstimate(
            hand=False, force_noise=0.0, torque_noise=0.0
        ),
    }
    demos = []
    for i, skill in enumerate(SKILLS):
        for k in range(per_skill):
            d = Demonstration(skill, (seed, i, k), rate_hz=RATE)
            rng = np.random.default_rng((seed, i, k, 0xF4))
            samples, est = [], {name: [] for name in estimates}
            try:
                while not d.finished:
                    s = d.step()
                    samples.append(s)
                    for name, e in estimates.items():
                        est[name].append(e.wrench(d.robot, s.force, s.torque, rng))
                # the simulated sensor point in the TCP frame: where the model's moments are
                point = (0.0, 0.0, d.robot.sensor_offset - d.robot.tool.tcp_offset)
                truth = d.annotation()
            finally:
                d.close()
            clean = ([s.force for s in samples], [s.torque for s in samples])
            streams = {'clean wrist sensor': clean}
            for name, v in est.items():
                streams[name] = ([f for f, _ in v], [m for _, m in v])
            demos.append((skill, samples, streams, point, truth))
    return demos


def _free(samples, truth: Annotation) -> np.ndarray:
    t = np.array([s.t for s in samples])
    return (t < truth.start - FREE_MARGIN_S) | (t > truth.end + FREE_MARGIN_S)


def calibrated(demos, stream) -> SegmentationParams:
    """Thresholds as `kroco calibrate` proposes them from the stream's free motion."""
    fs, ms = [], []
    for _, samples, streams, _, truth in demos:
        free = _free(samples, truth)
        f, m = (np.asarray(x) for x in streams[stream])
        fs.append(np.linalg.norm(f[free], axis=1))
        ms.append(np.linalg.norm(m[free], axis=1))
    floor_f = float(np.percentile(np.concatenate(fs), FLOOR_PERCENTILE))
    floor_m = float(np.percentile(np.concatenate(ms), FLOOR_PERCENTILE))
    paper = SegmentationParams()
    return SegmentationParams(
        force_threshold=max(CALIBRATE_MARGIN * floor_f, paper.force_threshold),
        torque_threshold=max(CALIBRATE_MARGIN * floor_m, paper.torque_threshold),
    )


def score(model, demos, stream, params, cutoff_hz=0.0):
    n_windows = n_free = n_ok = 0
    labels = []  # per demonstration: the label of its contact's window (None: no window)
    for skill, samples, streams, point, truth in demos:
        join = JoinParams() if stream.startswith('clean') else JoinParams(moment_point=point)
        # (the clean streams as they are: the simulator's sensor point, or left at the TCP)
        cond = (
            Conditioner(ConditioningParams(cutoff_hz=cutoff_hz, rate_hz=RATE))
            if cutoff_hz
            else None
        )
        seg = StreamSegmenter(params, conditioner=cond, join=join)
        ws = seg.segment(Samples.of(samples), *streams[stream])
        n_windows += len(ws)
        spans = [Interval(k, '', float(w.t[0]), float(w.t[-1])) for k, w in enumerate(ws)]
        n_free += sum(overlap(s, truth) == 0.0 for s in spans)
        best = most_overlapping(truth, spans)
        label = None if best is None else model.label(ws[best.key]).skill
        labels.append(label)
        n_ok += label == skill
    return n_windows, n_free, n_ok, labels


def sizes(demos, stream):
    """Median |f| [N] in contact and in free motion, and median |m| [Nm] in contact (the
    moments as the segmenter gets them, before any `moment_point`)."""
    inside, free, moment = [], [], []
    for _, samples, streams, _, truth in demos:
        t = np.array([s.t for s in samples])
        f = np.linalg.norm(np.asarray(streams[stream][0]), axis=1)
        m = np.linalg.norm(np.asarray(streams[stream][1]), axis=1)
        contact = (t >= truth.start) & (t <= truth.end)
        inside.append(f[contact])
        moment.append(m[contact])
        free.append(f[_free(samples, truth)])
    return tuple(float(np.median(np.concatenate(x))) for x in (inside, free, moment))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--per-skill', type=int, default=3, help='demonstrations per skill')
    ap.add_argument('--noise', type=float, default=0.5, help='estimate noise per axis [N]')
    ap.add_argument('--seed', type=int, default=11)
    args = ap.parse_args()
    model = SkillModel.load(default_model_path())
    demos = simulate(args.per_skill, args.noise, args.seed)
    n = len(demos)
    print(
        f'{describe()}; '
        f'{n} simulated demonstrations at {RATE:g} Hz, estimate noise {args.noise:g} N / '
        f'{args.noise / 10:g} Nm per axis'
    )
    for stream in demos[0][2]:
        c, fr, mc = sizes(demos, stream)
        print(
            f'  {stream:<27} median |f| in contact {c:5.2f} N, in free motion {fr:5.2f} N; '
            f'median |m| in contact {mc:5.2f} Nm'
        )
    paper = SegmentationParams()
    franka = SegmentationParams(force_threshold=5.0, torque_threshold=1.0)
    rows = [('clean wrist sensor', paper, 0.0), ('clean, moments at the TCP', paper, 0.0)]
    for stream in ('estimate (hand + noise)', 'estimate without the hand'):
        cal = calibrated(demos, stream)
        rows += [(stream, paper, 0.0), (stream, franka, 0.0), (stream, cal, 0.0)]
        rows.append((stream, cal, 10.0))
    print(
        f'{"stream":<27} {"thresholds":<22} {"windows":>7} {"in free motion":>14} '
        'recognised  label as clean'
    )
    clean = None
    for stream, params, cutoff in rows:
        nw, nf, ok, labels = score(model, demos, stream, params, cutoff)
        clean = labels if clean is None else clean
        same = sum(a == b for a, b in zip(labels, clean))
        th = f'{params.force_threshold:.2f} N / {params.torque_threshold:.2f} Nm'
        if cutoff:
            th += f', {cutoff:g} Hz'
        print(f'{stream:<27} {th:<22} {nw:>7} {nf:>14} {ok:>6}/{n} {same:>8}/{n}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
