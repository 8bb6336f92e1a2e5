#!/usr/bin/env python3
"""Soak: the live graph at 1 kHz under faults, for minutes; nothing acknowledged is lost.

What it injects, measures and requires is said in tests/support/soak.py, the harness
this runs (tests/processes/test_soak.py runs the same code for 90 s).

    .venv/bin/python bench/bench_soak.py --minutes 30
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import tempfile
from dataclasses import asdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tests'))  # support code

from support.soak import Soak, report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--minutes', type=float, default=30.0)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--rate', type=float, default=1000.0)
    ap.add_argument(
        '--fault-every',
        type=float,
        default=20.0,
        metavar='S',
        help='mean time between faults (default 20 s)',
    )
    ap.add_argument(
        '--window-cache',
        type=int,
        default=50,
        metavar='N',
        help="the classifier's window_cache_size (default 50: full before half-time)",
    )
    ap.add_argument('--workdir', help='keep the store and the graph log here')
    ap.add_argument('--json', help='write the figures to this file')
    a = ap.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    with contextlib.ExitStack() as stack:
        work = Path(a.workdir or stack.enter_context(tempfile.TemporaryDirectory()))
        work.mkdir(parents=True, exist_ok=True)
        log = stack.enter_context(open(work / 'graph.log', 'w'))
        soak = Soak(a.minutes * 60, a.seed, work, a.rate, a.fault_every, a.window_cache, log=log)
        r = soak.run()
    print(report(r), flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(asdict(r), indent=1))
    return 0 if not r.failures else 1


if __name__ == '__main__':
    sys.exit(main())
