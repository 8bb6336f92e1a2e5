#!/usr/bin/env python3
"""What signal conditioning costs per wrench sample, in the segmenter's core.

Times the conditioner alone (payload compensation, low-pass filter, both, and both with
re-zeroing) sample by sample on a 1 kHz stream of a turning tool, and prints the median
and the 99th percentile per sample. Asserts nothing about time.

    .venv/bin/python bench/bench_conditioning.py [--samples 20000]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from kroco_ros.core.conditioning import (
    ConditioningParams,
    Conditioner,
    Payload,
    RezeroParams,
)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--samples', type=int, default=20000)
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
    print(f'{platform.processor() or platform.machine()}, {n} samples at 1 kHz, per sample:')
    for name, params in cases.items():
        c = Conditioner(params)
        dt = np.empty(n)
        for k in range(n):
            a = time.perf_counter()
            c(int(t_ns[k]), f[k], m[k], q[k])
            dt[k] = time.perf_counter() - a
        p50, p99 = np.percentile(dt, [50, 99]) * 1e6
        print(f'  {name:<34} p50 {p50:6.1f} us   p99 {p99:6.1f} us')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
