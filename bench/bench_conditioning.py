#!/usr/bin/env python3
"""What signal conditioning costs per wrench sample, and what the low-pass filter does
for recognition under noisier sensors.

Times the conditioner alone (payload compensation, low-pass filter, both, and both with
re-zeroing) sample by sample on a 1 kHz stream of a turning tool, and prints the median
and the 99th percentile per sample. Asserts nothing about time. With --noise, also
simulates one demonstration of each skill at 250 Hz, adds white noise of 0.3, 0.5 and
1 N per axis (0.03, 0.05, 0.1 Nm: a Franka's estimated wrench is 0.3-1 N, docs/simulation.md),
and counts the skills whose windows and labels stay those of the clean stream without a
filter and with 20 Hz and 10 Hz cutoffs (about a minute of simulation).

    .venv/bin/python bench/bench_conditioning.py [--samples 20000] [--noise]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from machine import describe

from kroco_ros.core.conditioning import (
    Conditioner,
    ConditioningParams,
    Payload,
    RezeroParams,
)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--samples', type=int, default=20000)
    ap.add_argument('--noise', action='store_true', help='also recognition under noise')
    args = ap.parse_args()
    n = args.samples
    rng = np.random.default_rng(0)
    payload = Payload(1.5, (0.0, 0.01, 0.1), (0.3, -0.2, 0.5), (0.02, 0.01, -0.01))
    angle = np.linspace(0, 1.2, n)
    q = np.stack([np.sin(angle / 2), 0 * angle, 0 * angle, np.cos(angle / 2)], axis=1)
    f, m = payload.wrench(q)
    f += rng.normal(0, 0.06, f.shape)
    m += rng.normal(0, 0.003, m.shape)
    t_ns = np.arange(n, dtype=np.int64) * 1_000_000
    cases = {
        'payload': ConditioningParams(payload=payload),
        'low-pass (2nd order, 20 Hz)': ConditioningParams(cutoff_hz=20, rate_hz=1000),
        'payload + low-pass': ConditioningParams(cutoff_hz=20, rate_hz=1000, payload=payload),
        'payload + low-pass + re-zeroing': ConditioningParams(
            cutoff_hz=20, rate_hz=1000, payload=payload, rezero=RezeroParams(enabled=True)
        ),
    }
    print(f'{describe()}; {n} samples at 1 kHz, per sample:')
    for name, params in cases.items():
        c = Conditioner(params)
        dt = np.empty(n)
        for k in range(n):
            a = time.perf_counter()
            c(int(t_ns[k]), f[k], m[k], q[k])
            dt[k] = time.perf_counter() - a
        p50, p99 = np.percentile(dt, [50, 99]) * 1e6
        print(f'  {name:<34} p50 {p50:6.1f} us   p99 {p99:6.1f} us')
    if args.noise:
        recognition_under_noise()
    return 0


def _windows(samples, force, torque, conditioner=None):
    from kroco_ros.core.recognition.stream import StreamSegmenter
    from kroco_ros.core.samples import Samples

    return StreamSegmenter(conditioner=conditioner).segment(Samples.of(samples), force, torque)


def recognition_under_noise(rate: float = 250.0) -> None:
    from kroco_ros.core.recognition.model import SkillModel, default_model_path
    from kroco_ros.core.skills import SKILLS
    from kroco_ros.sim.teaching.session import Demonstration

    model = SkillModel.load(default_model_path())
    rng = np.random.default_rng(0)
    levels, cutoffs = ((0.3, 0.03), (0.5, 0.05), (1.0, 0.1)), (0.0, 20.0, 10.0)
    same = {(lv, c): [] for lv in levels for c in cutoffs}
    counts = {(lv, c): 0 for lv in levels for c in cutoffs}
    n_clean = 0
    for i, skill in enumerate(SKILLS):
        d = Demonstration(skill, (7, i), rate_hz=rate)
        try:
            clean = [d.step() for _ in range(d.n_samples)]
        finally:
            d.close()
        f0 = np.array([s.force for s in clean])
        m0 = np.array([s.torque for s in clean])
        ref = _windows(clean, f0, m0)
        labels = [model.label(w).skill for w in ref]
        n_clean += len(ref)
        for lv in levels:
            f = f0 + rng.normal(0, lv[0], f0.shape)
            m = m0 + rng.normal(0, lv[1], m0.shape)
            for c in cutoffs:
                cond = Conditioner(ConditioningParams(cutoff_hz=c, rate_hz=rate)) if c else None
                got = _windows(clean, f, m, cond)
                ok = len(got) == len(ref) and labels == [model.label(w).skill for w in got]
                same[(lv, c)].append(ok)
                counts[(lv, c)] += len(got)
    print(f'recognition under white noise, one demonstration per skill at {rate:g} Hz:')
    for (lv, c), oks in same.items():
        what = f'low-pass {c:g} Hz' if c else 'no filter'
        print(
            f'  noise {lv[0]:g} N / {lv[1]:g} Nm per axis, {what:<15} '
            f'windows and labels as clean: {sum(oks)}/{len(oks)} '
            f'({counts[(lv, c)]} windows, clean {n_clean})'
        )


if __name__ == '__main__':
    raise SystemExit(main())
