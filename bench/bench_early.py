"""Early recognition (issue 22): accuracy against the share of the contact seen and
against seconds since its start, beside tslearn's non-myopic early classifier, by 5-fold
cross-validation over the windows and on environments held out whole.

    .venv/bin/python bench/bench_early.py [DATASET] [--folds 5] [--plot OUT.png]
        [--no-peer] [--split cv|groups|both] [--calibration]

In each fold, a prefix model (core/recognition/prefix.py: the training windows' prefixes,
fitted as the classifier fits it, SkillModel.prefix_model) and the final model are fitted
on the training windows; each held-out window is cut at 10 % to 100 % of its duration and
after 0.25 to 2 s, and the prefix model labels each cut as the classifier labels an open
window (a cut of less than two samples, or one too short to measure, counts as wrong).
The peer (bench/peers/early.py, `make bench-deps`) is fitted on the same training
windows and reads the same cuts on the same 50 Hz grid, padded, never stretched.

Two splits: `cv`, 5 stratified folds of the windows (a window's environment may be in
training too), and `groups`, five folds of whole environments (core/recognition/asking.py
group_folds: no window of a held-out environment is trained on).

Earliness, the share of a window waited for before a label is committed to: the peer's
own non-myopic decision; kroco_ros's, the first provisional label (every 0.25 s, the
segmenter's default cadence) whose confidence is not below the model's ask threshold (a
label it would not ask about), else the final label at the close. Reliability of the
provisional confidence: the confidence of every held-out cut against whether it was
right, in ten bins, and the expected calibration error (ECE: the bins' |accuracy -
confidence| weighted by their share of the cuts).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'bench'))

from machine import describe  # noqa: E402
from plots import finish, pyplot  # noqa: E402

from kroco_ros.core.recognition.asking import group_folds  # noqa: E402
from kroco_ros.core.recognition.dataset import read_dataset  # noqa: E402
from kroco_ros.core.recognition.features import extract  # noqa: E402
from kroco_ros.core.recognition.model import SkillModel, default_model_path  # noqa: E402
from kroco_ros.core.recognition.prefix import Prefixes, prefix  # noqa: E402
from kroco_ros.core.recognition.training import windows_from_dataset  # noqa: E402

DATASET = ROOT / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'
FRACTIONS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
SECONDS = (0.25, 0.5, 1.0, 2.0)
CADENCE_S = 0.25


def _features(w) -> np.ndarray | None:
    if len(w) < 2 or w.duration <= 0:
        return None
    try:
        return extract(w)
    except ValueError:
        return None


def _read(model, cuts) -> tuple[list[str | None], np.ndarray]:
    """(label or None, confidence) of each cut by `model`, in one batch."""
    Z = [_features(c) for c in cuts]
    ok = [i for i, z in enumerate(Z) if z is not None]
    labels: list[str | None] = [None] * len(cuts)
    conf = np.zeros(len(cuts))
    if ok:
        p = model.predict_proba(np.array([Z[i] for i in ok]))
        for k, i in enumerate(ok):
            labels[i] = str(model.classes_[np.argmax(p[k])])
            conf[i] = float(p[k].max())
    return labels, conf


def ece(conf: np.ndarray, right: np.ndarray, bins: int = 10) -> tuple[float, list[tuple]]:
    """Expected calibration error and (low, high, n, mean confidence, accuracy) per bin."""
    edges = np.linspace(0.0, 1.0, bins + 1)
    k = np.clip(np.digitize(conf, edges[1:-1]), 0, bins - 1)
    rows, err = [], 0.0
    for b in range(bins):
        sel = k == b
        if sel.any():
            c, a = float(conf[sel].mean()), float(right[sel].mean())
            err += sel.mean() * abs(a - c)
            rows.append((edges[b], edges[b + 1], int(sel.sum()), c, a))
    return float(err), rows


class GroupCalibrated:
    """The prefix model with its Platt sigmoids fitted to decision values out of folds of
    whole environments (asking.py group_folds over the training prefixes' environments)
    instead of stratified folds of prefix rows: what a held-out-group calibration of the
    provisional confidence would give (`--calibration`). The model file keeps no
    environment per prefix row, so the classifier cannot do this yet."""

    def __init__(self, windows, skills, groups, C: float):
        from sklearn.preprocessing import MinMaxScaler

        from kroco_ros.core.recognition.prefix import prefix_training_set
        from kroco_ros.core.recognition.svm import _fold_jobs, _run, make_pipeline
        from kroco_ros.core.skills import SKILLS

        Z, ys, gs = [], [], []
        for w, sk, g in zip(windows, skills, groups):
            z, s = prefix_training_set([w], [sk])
            Z += list(z)
            ys += s
            gs += [g] * len(s)
        Z = np.array(Z)
        ids = np.array([SKILLS.index(x) for x in ys])
        X = MinMaxScaler().fit_transform(Z)
        everything = np.arange(len(ids))
        folds = [(np.setdiff1d(everything, te), te) for te in group_folds(gs)]
        k = len(np.unique(ids))
        dec = np.zeros((len(ids), k * (k - 1) // 2))
        _run(_fold_jobs(X, ids, C, 'scale', folds, dec))
        self.pipe = make_pipeline(C, 'scale').fit(Z, ids, svm__oof_decision=dec)
        self.classes_ = np.array([SKILLS[i] for i in np.unique(ids)], dtype=object)

    def predict_proba(self, Z):
        return self.pipe.predict_proba(Z)


def run_split(tw, folds, C, ask_below, peer: bool, calibration: bool = False) -> dict:
    y, W = np.array(tw.skills), tw.windows
    out: dict = {
        'fraction': {f: [] for f in FRACTIONS},
        'seconds': {s: [] for s in SECONDS},
        'peer_fraction': {f: [] for f in FRACTIONS},
        'peer_seconds': {s: [] for s in SECONDS},
        'final': [],
        'conf': [],
        'right': [],
        'earliness': [],
        'early_right': [],
        'peer_earliness': [],
        'peer_early_right': [],
        'gc_conf': [],
        'gc_right': [],
    }
    for test in folds:
        train = np.setdiff1d(np.arange(len(y)), test)
        p = Prefixes.of([W[i] for i in train], y[train].tolist())
        early = SkillModel(C=C).fit(p.features, p.skills)
        whole = SkillModel(C=C).fit(tw.features[train], y[train].tolist())
        out['final'] += list(whole.predict(tw.features[test]) == y[test])
        if calibration:
            env = np.asarray(tw.environments)
            gc = GroupCalibrated([W[i] for i in train], y[train].tolist(), env[train], C)
        if peer:
            from peers.early import TslearnEarly

            with warnings.catch_warnings():
                warnings.simplefilter('ignore')
                tp = TslearnEarly().fit([W[i] for i in train], y[train])
        for i in test:
            w = W[i]
            cuts = [prefix(w, f * w.duration) for f in FRACTIONS] + [prefix(w, s) for s in SECONDS]
            labels, conf = _read(early, cuts)
            right = np.array([lab == y[i] for lab in labels])
            for k, f in enumerate(FRACTIONS):
                out['fraction'][f].append(right[k])
            for k, s in enumerate(SECONDS):
                out['seconds'][s].append(right[len(FRACTIONS) + k])
            out['conf'] += list(conf[[z is not None for z in labels]])
            out['right'] += list(right[[z is not None for z in labels]])
            if calibration:
                gl, gconf = _read(gc, cuts)
                ok = [z is not None for z in gl]
                out['gc_conf'] += list(gconf[ok])
                out['gc_right'] += [lab == y[i] for lab, o in zip(gl, ok) if o]
            # Committed: the first confident provisional label, else the final one.
            ticks = np.arange(CADENCE_S, w.duration, CADENCE_S)
            tl, tc = _read(early, [prefix(w, t) for t in ticks])
            sure = [k for k in range(len(ticks)) if tl[k] is not None and tc[k] >= ask_below]
            if sure:
                out['earliness'].append(ticks[sure[0]] / w.duration)
                out['early_right'].append(tl[sure[0]] == y[i])
            else:
                out['earliness'].append(1.0)
                out['early_right'].append(whole.predict(tw.features[i][None])[0] == y[i])
            if peer:
                for f in FRACTIONS:
                    out['peer_fraction'][f].append(
                        tp.predict_prefix(cuts[FRACTIONS.index(f)]) == y[i]
                    )
                for k, s in enumerate(SECONDS):
                    out['peer_seconds'][s].append(
                        tp.predict_prefix(cuts[len(FRACTIONS) + k]) == y[i]
                    )
                lab, share = tp.early(w)
                out['peer_earliness'].append(share)
                out['peer_early_right'].append(lab == y[i])
    return out


def report(name: str, r: dict, y: np.ndarray, peer: bool) -> None:
    acc_final = float(np.mean(r['final']))
    common = max(np.mean(y == s) for s in set(y))
    print(f'\n== {name}')
    print(
        f'final model, whole windows: {acc_final:.1%}; always the most common skill: {common:.1%}'
    )
    head = '  seen           kroco_ros' + ('   tslearn NMEC' if peer else '')
    print(head)
    for f in FRACTIONS:
        peer_s = f'   {np.mean(r["peer_fraction"][f]):6.1%}' if peer else ''
        print(f'  {f:4.0%} of it      {np.mean(r["fraction"][f]):6.1%}{peer_s}')
    for s in SECONDS:
        peer_s = f'   {np.mean(r["peer_seconds"][s]):6.1%}' if peer else ''
        print(f'  {s:4.2f} s         {np.mean(r["seconds"][s]):6.1%}{peer_s}')
    half = float(np.mean(r['fraction'][0.5]))
    print(f'with half the contact seen: {half / acc_final:.0%} of the final accuracy (goal 85 %)')
    print(
        f'kroco_ros committed (first label not asked about): earliness '
        f'{np.mean(r["earliness"]):.1%} of the window, accuracy {np.mean(r["early_right"]):.1%}'
    )
    if peer:
        print(
            f'tslearn NMEC committed (its own decision): earliness '
            f'{np.mean(r["peer_earliness"]):.1%} of the window, '
            f'accuracy {np.mean(r["peer_early_right"]):.1%}'
        )
    e, rows = ece(np.array(r['conf']), np.array(r['right'], bool))
    print(f'provisional confidence on held-out cuts: ECE {e:.3f} ({len(r["conf"])} cuts)')
    _bins(rows)
    if r['gc_conf']:
        e, rows = ece(np.array(r['gc_conf']), np.array(r['gc_right'], bool))
        print(
            f'calibrated on folds of whole environments instead: ECE {e:.3f}, accuracy '
            f'{np.mean(r["gc_right"]):.1%} of the cuts (as shipped: {np.mean(r["right"]):.1%})'
        )
        _bins(rows)


def _bins(rows) -> None:
    for lo, hi, n, c, a in rows:
        print(
            f'  confidence {lo:.1f}-{hi:.1f}: {n:5d} cuts, mean confidence {c:.2f}, accuracy {a:.2f}'
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('dataset', nargs='?', default=str(DATASET))
    ap.add_argument('--folds', type=int, default=5)
    ap.add_argument('--plot', default=None)
    ap.add_argument('--no-peer', action='store_true')
    ap.add_argument('--split', choices=('cv', 'groups', 'both'), default='both')
    ap.add_argument(
        '--calibration',
        action='store_true',
        help='also a prefix model calibrated on folds of whole environments (ECE beside)',
    )
    args = ap.parse_args()
    tw = windows_from_dataset(read_dataset(args.dataset))
    y = np.array(tw.skills)
    shipped = SkillModel.load(default_model_path())
    C, ask_below = shipped.C_, shipped.ask_below
    peer = not args.no_peer
    if peer:
        import importlib.util

        if importlib.util.find_spec('tslearn') is None:
            sys.exit('bench_early: the peer needs tslearn (make bench-deps), or pass --no-peer')
    splits = {}
    if args.split in ('cv', 'both'):
        order = np.random.default_rng(0).permutation(len(y))
        splits[f'{args.folds}-fold over the windows'] = np.array_split(order, args.folds)
    if args.split in ('groups', 'both'):
        splits[f'{args.folds} folds of whole environments'] = group_folds(
            tw.environments, args.folds
        )
    print(f'{len(y)} windows, C = {C:g}, ask below {ask_below:.2f}; {describe()}')
    print(time.strftime('%d %B %Y, %H:%M'))
    results = {}
    for name, folds in splits.items():
        t0 = time.perf_counter()
        results[name] = run_split(tw, folds, C, ask_below, peer, args.calibration)
        report(name, results[name], y, peer)
        print(f'({time.perf_counter() - t0:.0f} s; load now {describe().rsplit(" ", 1)[1]})')
    if args.plot:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(6.0, 4.0))
        x = [100 * f for f in FRACTIONS]
        for (name, r), c in zip(results.items(), ('C0', 'C2')):
            ax.plot(
                x,
                [100 * np.mean(v) for v in r['fraction'].values()],
                'o-',
                color=c,
                label=f'kroco_ros prefix model, {name}',
            )
            if peer:
                ax.plot(
                    x,
                    [100 * np.mean(v) for v in r['peer_fraction'].values()],
                    's--',
                    color=c,
                    alpha=0.7,
                    label=f'tslearn non-myopic, {name}',
                )
        first = next(iter(results.values()))
        ax.axhline(
            100 * np.mean(first['final']),
            color='k',
            lw=0.8,
            ls='--',
            label='final model, whole window',
        )
        ax.axhline(
            100 * max(np.mean(y == s) for s in set(y)),
            color='grey',
            lw=0.8,
            ls=':',
            label='most common skill',
        )
        ax.set_xlabel('share of the contact seen [%]')
        ax.set_ylabel('accuracy [%]')
        ax.set_ylim(0, 100)
        finish(fig, ax, args.plot, legend='lower right')


if __name__ == '__main__':
    main()
