"""Cost of the teacher's corrections: storing one, retraining, labelling while retraining.

    .venv/bin/python bench/bench_corrections.py [--window-s 2] [--rate 250]

- storing one correction (SQLite WAL, fsynced commit; core.recognition.corrections.CorrectionStore.add)
  with 10 and with 10,000 already stored, for a window of `--window-s` seconds at `--rate`
  Hz (the driver's default rate): median and p99 of 50 adds each;
- retraining (`SkillModel.retrained`, one SVM fit, C kept) on the shipped default model's
  training set plus 0, 100 and 1,000 stored corrections (their features as labelled),
  with the classifier's thread settings (one BLAS thread, FIT_THREADS fitting threads);
- label latency (SkillClassifier.label on the shipped dataset's windows, back to back)
  with no retraining running and while the classifier's own worker retrains back to back
  on 800 + 1,000 corrections (a correction submitted whenever a retraining finished).

The store lives in a temporary directory on the same disk as /tmp.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

# E402 below: the environment is set before anything is imported, as the house rule asks
# of every script (discovery stays on this machine).
import numpy as np  # noqa: E402

from kroco_ros.core.recognition import corrections as corr  # noqa: E402
from kroco_ros.core.recognition import store_rows as rows  # noqa: E402
from kroco_ros.core.recognition.classifier import SkillClassifier  # noqa: E402
from kroco_ros.core.recognition.dataset import read_dataset  # noqa: E402
from kroco_ros.core.recognition.features import extract  # noqa: E402
from kroco_ros.core.recognition.model import SkillModel, default_model_path  # noqa: E402
from kroco_ros.core.recognition.segmentation import segment  # noqa: E402
from kroco_ros.core.recognition.svm import FIT_THREADS  # noqa: E402
from kroco_ros.core.recognition.threads import one_blas_thread  # noqa: E402
from kroco_ros.core.samples import Samples  # noqa: E402
from kroco_ros.core.skills import SKILLS  # noqa: E402


def _window(rng, seconds: float, rate: float) -> Samples:
    n = int(seconds * rate)
    t = 1.7e9 + np.arange(n) / rate
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    return Samples(
        t,
        rng.normal(0, 1e-3, (n, 3)),
        q,
        rng.normal(0, 5, (n, 3)),
        rng.normal(0, 0.1, (n, 3)),
        np.zeros(n),
        np.full(n, -1, np.int8),
    )


def _ms(a) -> str:
    a = np.asarray(a) * 1e3
    return f'median {np.median(a):7.2f} ms  p99 {np.percentile(a, 99):7.2f} ms'


def bench_store(tmp: Path, seconds: float, rate: float) -> None:
    rng = np.random.default_rng(0)
    w = _window(rng, seconds, rate)
    z = extract(w)
    store = corr.CorrectionStore(tmp / 'corrections.sqlite')
    filled = 0
    for target in (10, 10_000):
        # Fill up to `target` (a bench shortcut, not the add path).
        _bulk_insert(store, [_row(w, z, 0)] * (target - filled))
        filled = target
        times = []
        for k in range(50):
            t0 = time.perf_counter()
            store.add(w, z, 'press', window_id=k, stamp_ns=k, predicted='touch', model_version=1)
            times.append(time.perf_counter() - t0)
        filled += 50
        size = (tmp / 'corrections.sqlite').stat().st_size / 1e6
        print(f'store one correction, {target:6d} stored ({size:7.1f} MB): {_ms(times)}')
    store.close()


def bench_retrain(model: SkillModel, windows: list[Samples]) -> None:
    one_blas_thread()  # as in the classifier's process
    Z = np.array([extract(w) for w in windows])
    rng = np.random.default_rng(1)
    skills = model.training_skills_
    for n in (0, 100, 1000):
        idx = rng.integers(len(Z), size=n)
        extra = Z[idx] + rng.normal(0, 1e-3, (n, Z.shape[1])) * np.abs(Z[idx])
        extra_skills = [skills[i % len(skills)] for i in idx]
        times, cpu = [], []
        for _ in range(7):
            t0, c0 = time.perf_counter(), time.process_time()
            model.retrained(extra, extra_skills)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        print(
            f'retrain on {model.n_training_windows_} + {n:4d} corrections: '
            f'median {np.median(times) * 1e3:6.0f} ms  (min {min(times) * 1e3:.0f} ms, '
            f'CPU {np.median(cpu) * 1e3:.0f} ms on {FIT_THREADS} fitting threads)'
        )


def bench_label_while_retraining(model: SkillModel, windows: list[Samples], tmp: Path) -> None:
    """Labels on this thread while the classifier's own retraining worker (nice +10, its
    fitting threads) retrains back to back on 1,000 stored corrections: a feeder corrects
    a labelled window whenever a retraining has finished, as a busy teacher would."""
    store = corr.CorrectionStore(tmp / 'corrections.sqlite')
    _fill(store, windows, 1000)
    done = []
    c = SkillClassifier(
        model,
        store,
        retrained_model_path=tmp / 'model.npz',
        info=lambda text: done.append(time.perf_counter()) if text.startswith('retrained') else 0,
    )
    c.wait_idle(120)  # the retraining at start on what is stored
    quiet = []
    for i, w in enumerate(windows):
        t0 = time.perf_counter()
        c.label(w, i)
        quiet.append(time.perf_counter() - t0)
    stop = threading.Event()
    latest = [len(windows) - 1]  # a window the classifier still remembers

    def feed():
        k = 0
        while not stop.is_set():
            seen = len(done)
            c.submit(latest[0], SKILLS[k % len(SKILLS)], k, lambda r: None)
            k += 1
            while len(done) == seen and not stop.is_set():
                time.sleep(0.005)

    feeder = threading.Thread(target=feed)
    start = len(done)
    t_start = time.perf_counter()
    feeder.start()
    busy = []
    # At least three passes, and on until five retrainings have finished (a quiet machine
    # labels three passes before the first one ends), or two minutes.
    passes = 0
    while passes < 3 or (len(done) - start < 5 and time.perf_counter() - t_start < 120):
        for i, w in enumerate(windows):
            t0 = time.perf_counter()
            c.label(w, i)
            busy.append(time.perf_counter() - t0)
            latest[0] = i
        passes += 1
    wall = time.perf_counter() - t_start
    stop.set()
    feeder.join()
    c.close()
    store.close()
    n = len(done) - start
    print(f'label, no retraining running:     {_ms(quiet)}  (n={len(quiet)})')
    print(
        f'label, while retrainings run:     {_ms(busy)}  (n={len(busy)}; {n} retrainings on '
        f'{model.n_training_windows_} + 1000 corrections in {wall:.1f} s, each saved)'
    )


def _row(w: Samples, z: np.ndarray, k: int, window_id: int = 0, start_ns: int = 0) -> tuple:
    """One stored correction (press for touch) of window w with features z, as the store's
    insert takes it."""
    blobs = rows.pack(z), rows.pack(rows.window_to_array(w))
    return (window_id, start_ns, k, 'press', 'touch', 0, 1, 0.0, *blobs, '', 0, None)


def _bulk_insert(store: corr.CorrectionStore, items: list[tuple]) -> None:
    """Rows into the store in one transaction (a bench shortcut, not the add path)."""
    store._db.execute('BEGIN')
    store._db.executemany(rows.INSERT, items)
    store._db.execute('COMMIT')


def _fill(store: corr.CorrectionStore, windows: list[Samples], n: int) -> None:
    """n stored corrections of the windows, in one transaction."""
    items = []
    for k in range(n):
        w = windows[k % len(windows)]
        items.append(_row(w, extract(w), k, 100_000 + k, int(w.t[0] * 1e9) + k))
    _bulk_insert(store, items)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--window-s', type=float, default=2.0)
    ap.add_argument('--rate', type=float, default=250.0)
    ap.add_argument('--no-store', action='store_true', help='skip the cost of storing one')
    args = ap.parse_args()
    from machine import describe

    print(f'{describe()}; python {sys.version.split()[0]}')
    if not args.no_store:
        with tempfile.TemporaryDirectory(dir='/tmp') as tmp:
            bench_store(Path(tmp), args.window_s, args.rate)
    model = SkillModel.load(default_model_path())
    ds = read_dataset(ROOT / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5')
    windows = [max(segment(it.samples), key=lambda s: s.duration) for it in ds.interactions]
    windows = [w for w in windows if len(w) > 2]
    bench_retrain(model, windows)
    with tempfile.TemporaryDirectory(dir='/tmp') as tmp:
        bench_label_while_retraining(model, windows, Path(tmp))


if __name__ == '__main__':
    main()
