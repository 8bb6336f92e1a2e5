"""Early recognition retrained on corrections (issue 22 item 3): what a retraining costs
with 0, 100 and 1,000 stored corrections, and whether the classifier's memory grows
from one retraining to the next.

    .venv/bin/python bench/bench_early_retrain.py [--loops 12]

The corrections are the shipped dataset's windows (each with its own skill, as a teacher
would give it), stored by `CorrectionStore.add` with their prefixes cut as the classifier
cuts them when storing (core/recognition/prefix.py `prefix_rows`; its cost per window is
printed, at the dataset's 50 Hz and for a 2 s window at 1 kHz). Per count, the median of
`--repeats` retrainings done as SkillClassifier._retrain does them, with its thread
settings (one BLAS thread):

- before (the code of issue 22 until now): the store's training set and one fit of the
  final model; the prefix model stays the model file's;
- after, until the final model is in use and receipted: the same, plus the corrections'
  prefix rows read from the store (store_prefixes.py) and stacked under the training
  prefixes (the first retraining after a start reads every row's; later ones only those
  stored since);
- after, the prefix model fitted on them (on its own thread, prefix_refit.py, while the
  prefix model before it labels open windows);
- what the reverted attempt of 25 December added instead: every corrected window read
  back from the store and cut again (the fit of the prefix model on top).

Then `--loops` retrainings of a SkillClassifier on 1,000 stored corrections, one more
correction each (stored and receipted as the node does), its prefix model refitted each
time: the process's RSS after each (psutil), to see that nothing accumulates.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

# E402 below: the environment is set before anything is imported (the house rule).
import numpy as np  # noqa: E402
import psutil  # noqa: E402

from kroco_ros.core.recognition.classifier import SkillClassifier  # noqa: E402
from kroco_ros.core.recognition.corrections import CorrectionStore  # noqa: E402
from kroco_ros.core.recognition.dataset import read_dataset  # noqa: E402
from kroco_ros.core.recognition.features import extract  # noqa: E402
from kroco_ros.core.recognition.model import SkillModel, default_model_path  # noqa: E402
from kroco_ros.core.recognition.prefix import prefix_rows  # noqa: E402
from kroco_ros.core.recognition.store_prefixes import prefix_set  # noqa: E402
from kroco_ros.core.recognition.store_rows import window_of  # noqa: E402
from kroco_ros.core.recognition.threads import one_blas_thread  # noqa: E402
from kroco_ros.core.recognition.training import windows_from_dataset  # noqa: E402
from kroco_ros.core.samples import Samples  # noqa: E402

DATASET = ROOT / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'


def _fill(store: CorrectionStore, windows, skills, n: int, cut: bool = True) -> None:
    for k in range(n):
        w, s = windows[k % len(windows)], skills[k % len(skills)]
        store.add(
            w,
            extract(w),
            s,
            window_id=100_000 + k,
            stamp_ns=k,
            predicted='touch',
            prefixes=prefix_rows(w) if cut else None,
        )


def _timed(f):
    t0 = time.perf_counter()
    out = f()
    return out, time.perf_counter() - t0


def _windows_back(store: CorrectionStore) -> int:
    """The reverted attempt's extra work: every counted window read back and cut."""
    with store._lock:
        blobs = store._db.execute(
            f'SELECT samples FROM corrections WHERE id IN ({store._counted_sql(None)})'
        ).fetchall()
    return sum(len(prefix_rows(window_of(b))) for (b,) in blobs)


def bench_counts(model: SkillModel, windows, skills, repeats: int, tmp: Path) -> None:
    base_fit = model.prefix_model()
    print(
        f'the model file: {model.n_training_windows_} windows, '
        f'{len(model.prefixes_.skills)} training prefixes'
    )
    for n in (0, 100, 1000):
        store = CorrectionStore(tmp / f'c{n}.sqlite')
        _fill(store, windows, skills, n)
        before, first, later = [], [], []

        def after(store=store):
            Z, s = store.training_set()
            P = prefix_set(store)
            return P, model.retrained(Z, s, P, standby=base_fit)

        for _ in range(repeats):
            t0 = time.perf_counter()
            Z, s = store.training_set()
            model.retrained(Z, s)
            before.append(time.perf_counter() - t0)
            store._prefix_memo.clear()  # as after a start: every row's prefixes read
            (P, new), dt = _timed(after)
            first.append(dt)
            _, dt = _timed(after)  # later: only the rows stored since are read
            later.append(dt)
        _, fit = _timed(new.prefix_model)
        fit = fit if new.prefixes_ is not model.prefixes_ else 0.0
        _, back = _timed(lambda s=store: _windows_back(s))
        print(
            f'{n:5d} corrections ({len(P[1]):5d} prefix rows): before '
            f'{np.median(before) * 1e3:4.0f} ms; after, the final model in use: '
            f'{np.median(later) * 1e3:4.0f} ms ({np.median(first) * 1e3:.0f} ms the first '
            f'time after a start), its prefix model fitted {fit:.1f} s later; the windows '
            f'read back and cut instead: {back * 1e3:.0f} ms'
        )
        store.close()


def bench_memory(model: SkillModel, windows, skills, loops: int, tmp: Path) -> None:
    store = CorrectionStore(tmp / 'soak.sqlite')
    _fill(store, windows, skills, 1000)
    c = SkillClassifier(model, store, retrained_model_path=tmp / 'model.npz')
    assert c.wait_idle(600)  # the retraining at start on what is stored
    proc = psutil.Process()
    rss, fits = [proc.memory_info().rss], []
    for k in range(loops):
        w = windows[k % len(windows)]
        c.label(w, 900_000 + k)
        c.correct(900_000 + k, skills[(k + 1) % len(skills)], k)
        t0 = time.perf_counter()
        assert c.wait_idle(600)
        fits.append(time.perf_counter() - t0)
        rss.append(proc.memory_info().rss)
    c.close()
    store.close()
    mb = np.array(rss) / 2**20
    half = len(mb) // 2
    print(
        f'{loops} retrainings on 1,000 + 1 .. {loops} corrections, prefix model refitted '
        f'each (median {np.median(fits):.1f} s from the correction to both fitted): RSS '
        + ' '.join(f'{x:.0f}' for x in mb)
        + f' MiB; second half {mb[half:].min():.0f}-{mb[half:].max():.0f} MiB '
        f'({(mb[-1] - mb[half]) / mb[half] * 100:+.1f} % over it)'
    )


def _one_khz_window(seconds: float = 2.0) -> Samples:
    rng = np.random.default_rng(0)
    n = int(seconds * 1000)
    t = 1.7e9 + np.arange(n) / 1000.0
    force = np.column_stack([np.zeros(n), np.zeros(n), 8 + rng.normal(0, 0.1, n)])
    pos = np.column_stack([0.04 * (t - t[0]), np.zeros(n), np.zeros(n)])
    return Samples(
        t,
        pos,
        np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        force,
        rng.normal(0, 0.01, (n, 3)),
        np.zeros(n),
        np.full(n, -1, np.int8),
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--loops', type=int, default=12)
    args = ap.parse_args()
    from machine import describe

    print(f'{describe()}; python {sys.version.split()[0]}')
    one_blas_thread()  # as in the classifier's process
    model = SkillModel.load(default_model_path())
    tw = windows_from_dataset(read_dataset(DATASET))
    windows, skills = tw.windows, tw.skills
    cut = [_timed(lambda w=w: prefix_rows(w))[1] for w in windows[:200]]
    one_khz = _one_khz_window()
    fast = [_timed(lambda: prefix_rows(one_khz))[1] for _ in range(20)]
    print(
        f'cutting a window into its prefixes when storing it: median {np.median(cut) * 1e3:.1f} '
        f"ms (the dataset's 50 Hz windows), {np.median(fast) * 1e3:.1f} ms (2 s at 1 kHz)"
    )
    with tempfile.TemporaryDirectory(dir='/tmp') as tmp:
        bench_counts(model, windows, skills, args.repeats, Path(tmp))
        if args.loops:
            bench_memory(model, windows, skills, args.loops, Path(tmp))
    return 0


if __name__ == '__main__':
    sys.exit(main())
