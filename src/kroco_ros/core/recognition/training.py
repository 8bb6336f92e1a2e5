"""Training windows from a KROCO-layout dataset, and the evaluation of the skill model.

Windows (paper Sec. V-B): every /data entry is one labelled demonstration; it is segmented
with the core segmenter (Sec. IV-B) and its contact window is the labelled one. An entry
with several windows keeps the longest; entries without a usable window are skipped.
Nothing is lost silently: every skipped entry is listed with its reason, and entries with
several windows are counted.

Evaluation: stratified 5-fold accuracy with per-skill precision and recall and the
confusion matrix (Fig. 9c), leave-one-group-out accuracy (environment, tool, teaching-style
family), the mutual
information score of each feature (Fig. 5), accuracy over the k best features (Fig. 6),
training time and per-window feature + prediction latency.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..samples import Samples
from ..skills import SKILLS
from .dataset import Dataset, family_values
from .features import FEATURE_NAMES, N_FEATURES, extract
from .model import SkillModel
from .segmentation import SegmentationParams, segment
from .svm import RANDOM_STATE, make_pipeline, quiet_small_folds


@dataclass
class TrainingWindows:
    """The labelled contact windows of a dataset, with what was left out and why."""

    windows: list[Samples]
    features: np.ndarray  # (n, 33)
    skills: list[str]
    keys: list[str]  # /data entry of each window
    tools: list[str]
    environments: list[str]
    # The teacher's pace per window: the entry's `speed` attribute (1 nominal, 2 twice as
    # fast) where the dataset has one, else NaN; see `window_speeds`.
    speeds: list[float] = field(default_factory=list)
    # The entry's teaching-style families other than the defaults ('wall+search'), or
    # 'plain' (also for datasets made before families): see `leave_one_family_out`.
    families: list[str] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (entry, reason)
    several: list[tuple[str, int]] = field(default_factory=list)  # (entry, n windows)
    n_entries: int = 0
    source: str = ''

    def __len__(self) -> int:
        return len(self.skills)

    def summary(self) -> str:
        s = f'{len(self)} windows from {self.n_entries} entries of {self.source or "the dataset"}'
        if self.several:
            s += f'; {len(self.several)} entries had several contact windows (longest kept)'
        if self.skipped:
            s += f'; {len(self.skipped)} entries skipped'
        return s


def windows_from_dataset(
    dataset: Dataset, params: SegmentationParams = SegmentationParams()
) -> TrainingWindows:
    """Segment every entry of `dataset` and take its contact window (the longest if several).

    Entries the dataset reader already refused (unknown labels, NaN rows, bad shapes) are
    carried over into `skipped`; so are entries with no contact window and windows whose
    features cannot be computed (too short to measure)."""
    out = TrainingWindows(
        [],
        np.empty((0, N_FEATURES)),
        [],
        [],
        [],
        [],
        skipped=[(k, why) for k, why in dataset.skipped],
        n_entries=len(dataset) + len(dataset.skipped),
        source=dataset.path,
    )
    rows = []
    for it in dataset.interactions:
        wins = segment(it.samples, params)
        if not wins:
            peak = float(np.linalg.norm(it.samples.force, axis=1).max()) if len(it.samples) else 0.0
            out.skipped.append(
                (
                    it.key,
                    f'no contact window (peak force {peak:.2f} N, '
                    f'threshold {params.force_threshold} N)',
                )
            )
            continue
        if len(wins) > 1:
            out.several.append((it.key, len(wins)))
        w = max(wins, key=lambda s: s.duration)
        try:
            z = extract(w)
        except ValueError as e:
            out.skipped.append((it.key, f'contact window too short: {e}'))
            continue
        rows.append(z)
        out.windows.append(w)
        out.skills.append(it.skill)
        out.keys.append(it.key)
        out.tools.append(it.tool)
        out.environments.append(it.environment)
        out.families.append(it.family)
        try:
            out.speeds.append(float(it.attrs['speed']))
        except (KeyError, TypeError, ValueError):
            out.speeds.append(float('nan'))
    if rows:
        out.features = np.vstack(rows)
    return out


def labels(skills: list[str]) -> np.ndarray:
    """Class ids (KROCO order) of skill ids."""
    return np.array([SKILLS.index(s) for s in skills], dtype=np.int64)


def stratified_folds(y: np.ndarray, n: int = 5) -> list[tuple[np.ndarray, np.ndarray]]:
    """The stratified k-fold (train, test) splits every evaluation uses: k = `n`, or
    fewer if a skill has fewer windows, shuffled with the fixed RANDOM_STATE."""
    from sklearn.model_selection import StratifiedKFold

    k = int(min(n, np.unique(y, return_counts=True)[1].min()))
    if k < 2:
        raise ValueError('cross-validation needs at least 2 windows of every skill')
    cv = StratifiedKFold(n_splits=k, shuffle=True, random_state=RANDOM_STATE)
    return list(cv.split(np.zeros(len(y)), y))


def predict_labels(pipe, Z: np.ndarray) -> np.ndarray:
    """Labels by the model's rule: the most probable class."""
    return pipe.classes_[np.argmax(pipe.predict_proba(Z), axis=1)]


def held_out_predictions(
    Z: np.ndarray, y: np.ndarray, C: float, splits: list[tuple[np.ndarray, np.ndarray]]
) -> np.ndarray:
    """The fold loop: for each (train, test) split, the paper's pipeline fitted on the
    training rows labels the test rows. Rows in no test set stay -1."""
    pred = np.full(len(y), -1, dtype=y.dtype)
    with quiet_small_folds():
        for tr, te in splits:
            pred[te] = predict_labels(make_pipeline(C).fit(Z[tr], y[tr]), Z[te])
    return pred


def cross_validate(Z: np.ndarray, y: np.ndarray, C: float, folds: int = 5) -> dict:
    """Stratified k-fold: accuracy per fold, out-of-fold predictions, confusion matrix,
    per-skill precision and recall."""
    from sklearn.metrics import confusion_matrix, precision_recall_fscore_support

    splits = stratified_folds(y, folds)
    pred = held_out_predictions(Z, y, C, splits)
    acc = [float((pred[te] == y[te]).mean()) for _, te in splits]
    classes = np.unique(y)
    prec, rec, _, support = precision_recall_fscore_support(
        y, pred, labels=classes, zero_division=0
    )
    return {
        'folds': len(acc),
        'accuracy': float(np.mean(acc)),
        'accuracy_std': float(np.std(acc)),
        'fold_accuracy': acc,
        'skills': [SKILLS[c] for c in classes],
        'confusion': confusion_matrix(y, pred, labels=classes).tolist(),
        'precision': {SKILLS[c]: float(p) for c, p in zip(classes, prec)},
        'recall': {SKILLS[c]: float(r) for c, r in zip(classes, rec)},
        'support': {SKILLS[c]: int(s) for c, s in zip(classes, support)},
        'predictions': pred,
    }


def leave_one_group_out(Z: np.ndarray, y: np.ndarray, groups: list[str], C: float) -> dict:
    """Train on all groups but one, test on that one, for every group (environment, tool):
    every window of the held-out group, whatever its skill, is tested together. A group
    whose skills are missing from the other groups cannot be recognised; that is reported
    per group, not hidden. The out-of-group predictions of all windows give a confusion
    matrix over the skills."""
    from sklearn.metrics import confusion_matrix

    g = np.asarray(groups)
    names = sorted(set(groups))
    per: dict[str, dict[str, Any]] = {}
    correct = correct_seen = n_seen = 0
    splits = [(np.flatnonzero(g != name), np.flatnonzero(g == name)) for name in names]
    trainable = [len(np.unique(y[tr])) >= 2 for tr, _ in splits]
    pred_all = held_out_predictions(Z, y, C, [s for s, ok in zip(splits, trainable) if ok])
    for name, (tr, te), ok_to_train in zip(names, splits, trainable):
        if not ok_to_train:
            per[name] = {
                'n': len(te),
                'accuracy': None,
                'note': 'the other groups hold fewer than 2 skills',
            }
            continue
        ok = pred_all[te] == y[te]
        seen = np.isin(y[te], y[tr])
        correct += int(ok.sum())
        correct_seen += int(ok[seen].sum())
        n_seen += int(seen.sum())
        unseen = sorted({SKILLS[c] for c in y[te]} - {SKILLS[c] for c in y[tr]})
        per[name] = {
            'n': len(te),
            'accuracy': float(ok.mean()),
            **({'skills_unseen_in_training': unseen} if unseen else {}),
        }
    tested = sum(v['n'] for v in per.values() if v['accuracy'] is not None)
    classes = np.unique(y)
    done = pred_all >= 0
    accs = [v['accuracy'] for v in per.values() if v['accuracy'] is not None]
    return {
        'groups': per,
        'n_groups': len(names),
        'accuracy': correct / tested if tested else None,  # over all held-out windows
        'mean_group_accuracy': float(np.mean(accs)) if accs else None,
        # A skill demonstrated only in the held-out group cannot be recognised by any
        # classifier; this is the accuracy over the windows whose skill was trained.
        'accuracy_seen_skills': correct_seen / n_seen if n_seen else None,
        'n_seen_skills': n_seen,
        'skills': [SKILLS[c] for c in classes],
        'recall': {
            SKILLS[c]: float((pred_all[done & (y == c)] == c).mean())
            for c in classes
            if (done & (y == c)).any()
        },
        'confusion': confusion_matrix(y[done], pred_all[done], labels=classes).tolist(),
    }


def leave_one_family_out(Z: np.ndarray, y: np.ndarray, families: list[str], C: float) -> dict:
    """For every non-default teaching-style family value (issue 19: a surface, a search,
    an ending ...), train on every window without it and test on the windows with it.
    Unlike environments, families overlap (an entry 'wall+search' is held out with both
    `wall` and `search`), so each value is its own split. Per value: the windows tested,
    the accuracy, per-skill recall and counts, the confusion over the skills; overall the
    minimum accuracy and its value (issue 19: each at least 90 %)."""
    from sklearn.metrics import confusion_matrix

    parts = [set(family_values(f)) for f in families]
    values = sorted(set().union(*parts)) if parts else []
    classes = np.unique(y)
    per: dict[str, dict[str, Any]] = {}
    for v in values:
        test = np.array([v in p for p in parts])
        tr, te = np.flatnonzero(~test), np.flatnonzero(test)
        if len(np.unique(y[tr])) < 2:
            per[v] = {'n': len(te), 'accuracy': None, 'note': 'fewer than 2 skills without it'}
            continue
        pred = held_out_predictions(Z, y, C, [(tr, te)])[te]
        yt = y[te]
        unseen = sorted({SKILLS[c] for c in yt} - {SKILLS[c] for c in y[tr]})
        per[v] = {
            'n': len(te),
            'accuracy': float((pred == yt).mean()),
            'recall': {SKILLS[c]: float((pred[yt == c] == c).mean()) for c in np.unique(yt)},
            'support': {SKILLS[c]: int((yt == c).sum()) for c in np.unique(yt)},
            'skills': [SKILLS[c] for c in classes],
            'confusion': confusion_matrix(yt, pred, labels=classes).tolist(),
            **({'skills_unseen_in_training': unseen} if unseen else {}),
        }
    scored = {v: r['accuracy'] for v, r in per.items() if r['accuracy'] is not None}
    worst = min(scored, key=lambda v: scored[v]) if scored else None
    return {
        'values': per,
        'n_values': len(values),
        'n_plain': sum(not p for p in parts),
        'minimum': scored[worst] if worst is not None else None,
        'minimum_value': worst,
        **({} if values else {'note': 'every window is plain (no family attribute)'}),
    }


def median_tcp_speed(window: Samples) -> float:
    """Median TCP speed [m/s] of a window on the features' 50 Hz grid: how fast the teacher
    moved, measured, for datasets without a `speed` attribute."""
    from .features import RESAMPLE_HZ, resample_grid

    p = resample_grid(window)[0]
    return float(np.median(np.linalg.norm(np.diff(p, axis=0), axis=1)) * RESAMPLE_HZ)


def window_speeds(tw: TrainingWindows) -> tuple[np.ndarray, str]:
    """The pace of every window and where it came from: the entries' `speed` attribute if
    every entry has one, else the measured median TCP speed."""
    s = np.asarray(tw.speeds, dtype=np.float64)
    if len(s) == len(tw) and len(s) and np.isfinite(s).all():
        return s, 'entry attribute speed'
    return np.array([median_tcp_speed(w) for w in tw.windows]), 'median TCP speed [m/s]'


def leave_one_style_out(
    Z: np.ndarray, y: np.ndarray, measure: np.ndarray, C: float, held_out: str = 'highest'
) -> dict:
    """Within each skill, hold out the third of its windows with the highest (or lowest)
    `measure` (the teacher's speed, the contact duration) and train on the other two
    thirds of every skill: does the model carry over to a style it was not shown?
    Accuracy, per-skill recall and the confusion over the held-out windows."""
    from sklearn.metrics import confusion_matrix

    m = np.asarray(measure, dtype=np.float64)
    test = np.zeros(len(y), dtype=bool)
    for c in np.unique(y):
        idx = np.flatnonzero(y == c)
        order = idx[np.argsort(m[idx] if held_out == 'highest' else -m[idx], kind='stable')]
        n_test = len(idx) // 3
        if n_test:
            test[order[len(idx) - n_test :]] = True
    train = ~test
    if len(np.unique(y[train])) < 2 or not test.any():
        return {'accuracy': None, 'n': int(test.sum()), 'note': 'too few windows per skill'}
    pred = held_out_predictions(Z, y, C, [(np.flatnonzero(train), np.flatnonzero(test))])[test]
    classes = np.unique(y)
    yt = y[test]
    edge = np.min if held_out == 'highest' else np.max  # the held-out third starts here
    return {
        'held_out': f'the third of each skill with the {held_out} value',
        'n': int(test.sum()),
        'accuracy': float((pred == yt).mean()),
        'recall': {SKILLS[c]: float((pred[yt == c] == c).mean()) for c in np.unique(yt)},
        'threshold': {SKILLS[c]: float(edge(m[test & (y == c)])) for c in np.unique(yt)},
        'skills': [SKILLS[c] for c in classes],
        'confusion': confusion_matrix(yt, pred, labels=classes).tolist(),
    }


def mutual_information_with_skill(Z: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The mutual information of each feature with the skill (Fig. 5; scikit-learn's
    `mutual_info_classif`, a nearest-neighbour estimate), on the [0, 1]-scaled features:
    the first paper's feature ranking, which `k_best_curve` follows."""
    from sklearn.feature_selection import mutual_info_classif
    from sklearn.preprocessing import MinMaxScaler

    return mutual_info_classif(MinMaxScaler().fit_transform(Z), y, random_state=RANDOM_STATE)


def k_best_curve(
    Z: np.ndarray, y: np.ndarray, mi: np.ndarray, C: float, folds: int = 5
) -> list[dict]:
    """5-fold accuracy using the k best features by MI, k = 1..30 (Fig. 6)."""
    order = np.argsort(-mi, kind='stable')
    splits = stratified_folds(y, folds)
    out = []
    for k in range(1, Z.shape[1] + 1):
        cols = order[:k]
        right = int((held_out_predictions(Z[:, cols], y, C, splits) == y).sum())
        out.append({'k': k, 'added': FEATURE_NAMES[cols[-1]], 'accuracy': right / len(y)})
    return out


def training_time(Z: np.ndarray, skills: list[str], C: float, repeats: int = 5) -> dict:
    """Seconds to fit the final model (scaler + probability SVM) on all windows: best and
    median of `repeats` (the paper's 1.39 s on 400 windows)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        SkillModel(C=C).fit(Z, skills)
        times.append(time.perf_counter() - t0)
    return {'n_windows': len(Z), 'best_s': min(times), 'median_s': float(np.median(times))}


def latency(model: SkillModel, windows: list[Samples], repeats: int = 3) -> dict:
    """Per-window seconds of feature extraction + prediction + novelty: wall clock (p50, p99, max) and
    this process's CPU time (p50, p99). On a shared machine the wall-clock tail is mostly
    time spent waiting for a core; the CPU time is the work a label costs."""
    wall, cpu = [], []
    for _ in range(repeats):
        for w in windows:
            c0, t0 = time.process_time(), time.perf_counter()
            model.label(w)  # what the classifier node calls: features, skill, novelty
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    t, c = np.asarray(wall), np.asarray(cpu)
    return {
        'n': len(t),
        'p50_s': float(np.percentile(t, 50)),
        'p99_s': float(np.percentile(t, 99)),
        'max_s': float(t.max()),
        'cpu_p50_s': float(np.percentile(c, 50)),
        'cpu_p99_s': float(np.percentile(c, 99)),
    }
