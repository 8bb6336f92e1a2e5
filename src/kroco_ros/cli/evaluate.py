"""`kroco evaluate DATASET`: how well the paper's pipeline recognises the skills of a dataset.

Stratified 5-fold accuracy with per-skill precision and recall (Fig. 9c); generalisation:
leave-one-environment-out and leave-one-tool-out over all windows, leave-one-family-out
(each non-default teaching-style family value held out: trained on the windows without it,
tested on those with it; the minimum over the values), leave-one-style-out
(within each skill the fastest third of the teachers held out, by the entries' `speed`
attribute or else the measured median TCP speed; the same for the longest and the shortest
third of contact durations), each with the confusion of the skills that fall short of 90 %;
training time, feature + prediction latency per window, MI feature scores (Fig. 5) and accuracy over the k best features
(Fig. 6). `--model` evaluates with that model's hyper-parameters and also scores the model
itself on the dataset; `--json` prints the same figures machine-readable; `--figures DIR`
draws them.
"""

from __future__ import annotations

import argparse

from . import CliError
from .options import add_dataset_arguments, load_windows


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('dataset', help='KROCO-layout HDF5 file')
    parser.add_argument('--model', help='a saved model: use its C, and score it on the dataset')
    parser.add_argument('--json', action='store_true', help='print the figures as JSON')
    parser.add_argument(
        '--figures',
        metavar='DIR',
        help='write confusion.png, mutual_information.png, k_best.png to DIR',
    )
    parser.add_argument('--folds', type=int, default=5)
    add_dataset_arguments(parser)
    parser.add_argument(
        '--no-k-best',
        action='store_true',
        help='skip the k-best-features curve (one cross-validation per feature)',
    )


def evaluate(tw, C: float | None, model=None, folds: int = 5, k_best: bool = True) -> dict:
    """All figures of one evaluation as a JSON-ready dict."""
    import numpy as np

    from ..core.recognition import training as T
    from ..core.recognition.features import FEATURE_NAMES
    from ..core.recognition.model import SkillModel
    from ..core.recognition.svm import choose_c

    Z, y = tw.features, T.labels(tw.skills)
    res: dict = {
        'dataset': tw.source,
        'n_entries': tw.n_entries,
        'n_windows': len(tw),
        'skipped': [{'entry': k, 'reason': r} for k, r in tw.skipped],
        'entries_with_several_windows': len(tw.several),
    }
    if C is None:
        C, scores = choose_c(Z, y, folds=folds)
        res['c_search'] = {f'{c:g}': a for c, a in scores.items()}
    res['C'] = C
    cv = T.cross_validate(Z, y, C, folds)
    cv.pop('predictions')
    res['cross_validation'] = cv
    res['leave_one_environment_out'] = T.leave_one_group_out(Z, y, tw.environments, C)
    res['leave_one_tool_out'] = T.leave_one_group_out(Z, y, tw.tools, C)
    res['leave_one_family_out'] = T.leave_one_family_out(Z, y, tw.families, C)
    speeds, source = T.window_speeds(tw)
    durations = Z[:, FEATURE_NAMES.index('duration')]
    res['leave_one_style_out'] = {
        'speed': {'measure': source, **T.leave_one_style_out(Z, y, speeds, C, 'highest')},
        'duration_longest': {
            'measure': 'contact duration [s]',
            **T.leave_one_style_out(Z, y, durations, C, 'highest'),
        },
        'duration_shortest': {
            'measure': 'contact duration [s]',
            **T.leave_one_style_out(Z, y, durations, C, 'lowest'),
        },
    }
    res['training_time'] = T.training_time(Z, tw.skills, C)
    final = SkillModel(C=C).fit(Z, tw.skills)
    if model is not None:
        pred = model.predict(Z)
        res['given_model'] = {
            'trained_on': model.trained_on,
            'model_version': model.model_version,
            'n_training_windows': model.n_training_windows_,
            'C': model.C_,
            'accuracy_on_dataset': float(np.mean(pred == np.array(tw.skills))),
        }
    lat = T.latency(model or final, tw.windows)
    res['latency_per_window'] = lat
    mi = T.mutual_information_with_skill(Z, y)
    # The report's key, read by --figures and by users' scripts: kept as it was.
    res['mutual_information'] = {n: float(v) for n, v in zip(FEATURE_NAMES, mi)}
    if k_best:
        res['k_best'] = T.k_best_curve(Z, y, mi, C, folds)
    return res


def report_text(r: dict) -> str:
    cv = r['cross_validation']
    lines = [
        f'{r["dataset"]}: {r["n_windows"]} windows from {r["n_entries"]} entries'
        + (f', {len(r["skipped"])} skipped' if r['skipped'] else '')
        + (
            f', {r["entries_with_several_windows"]} with several windows (longest kept)'
            if r['entries_with_several_windows']
            else ''
        ),
        f'C = {r["C"]:g}'
        + (
            ' (5-fold CV: ' + ', '.join(f'{c}: {a:.4f}' for c, a in r['c_search'].items()) + ')'
            if r.get('c_search')
            else ''
        ),
        f'{cv["folds"]}-fold accuracy: {100 * cv["accuracy"]:.2f} % (std {100 * cv["accuracy_std"]:.2f})',
        f'{"skill":16s} {"precision":>9s} {"recall":>7s} {"n":>4s}',
    ]
    for s in cv['skills']:
        lines.append(
            f'{s:16s} {cv["precision"][s]:9.3f} {cv["recall"][s]:7.3f} {cv["support"][s]:4d}'
        )
    lines.append(
        'confusion (rows: true, columns: predicted, ' + ' '.join(s[:5] for s in cv['skills']) + ')'
    )
    lines += ['  ' + ' '.join(f'{v:5d}' for v in row) for row in cv['confusion']]
    for key, what in (('leave_one_environment_out', 'environment'), ('leave_one_tool_out', 'tool')):
        g = r[key]
        acc = g['accuracy']
        seen = g.get('accuracy_seen_skills')
        lines.append(
            f'leave-one-{what}-out accuracy: '
            + (f'{100 * acc:.2f} %' if acc is not None else 'n/a')
            + (
                f'; {100 * seen:.2f} % over the {g["n_seen_skills"]} windows whose skill '
                f'is demonstrated in another {what} too'
                if seen is not None
                else ''
            )
            + ' ('
            + ', '.join(
                f'{n}: '
                + (f'{100 * v["accuracy"]:.1f} %' if v['accuracy'] is not None else 'n/a')
                + f' of {v["n"]}'
                for n, v in g['groups'].items()
            )
            + ')'
        )
        lines += _short_skills(g)
    lines += _family_lines(r['leave_one_family_out'])
    for key, what in (
        ('speed', 'the fastest third'),
        ('duration_longest', 'the longest third'),
        ('duration_shortest', 'the shortest third'),
    ):
        g = r['leave_one_style_out'][key]
        acc = g['accuracy']
        lines.append(
            f'leave-one-style-out, {what} of each skill by {g["measure"]} held out: '
            + (f'{100 * acc:.2f} % of {g["n"]}' if acc is not None else f'n/a ({g["note"]})')
        )
        if acc is not None:
            lines += _short_skills(g)
    t = r['training_time']
    lines.append(
        f'training on {t["n_windows"]} windows: {t["best_s"]:.3f} s (median {t["median_s"]:.3f} s)'
    )
    lat = r['latency_per_window']
    lines.append(
        f'features + prediction + novelty per window: p50 {1e3 * lat["p50_s"]:.3f} ms, '
        f'p99 {1e3 * lat["p99_s"]:.3f} ms wall clock; CPU time p50 '
        f'{1e3 * lat["cpu_p50_s"]:.3f} ms, p99 {1e3 * lat["cpu_p99_s"]:.3f} ms (n = {lat["n"]})'
    )
    if 'given_model' in r:
        gm = r['given_model']
        lines.append(
            f'model {gm["trained_on"]} v{gm["model_version"]} on this dataset: '
            f'{100 * gm["accuracy_on_dataset"]:.2f} % correct'
        )
    mi = sorted(r['mutual_information'].items(), key=lambda kv: -kv[1])
    lines.append('best features by MI: ' + ', '.join(f'{n} {v:.2f}' for n, v in mi[:8]))
    if 'k_best' in r:
        kb = r['k_best']
        best = max(kb, key=lambda d: d['accuracy'])
        lines.append(
            f'k best features: k=1 {100 * kb[0]["accuracy"]:.1f} %, k=5 '
            f'{100 * kb[min(4, len(kb) - 1)]["accuracy"]:.1f} %, k=10 '
            f'{100 * kb[min(9, len(kb) - 1)]["accuracy"]:.1f} %, best k={best["k"]} '
            f'{100 * best["accuracy"]:.1f} %, all {100 * kb[-1]["accuracy"]:.1f} %'
        )
    return '\n'.join(lines)


def _family_lines(g: dict) -> list[str]:
    """Leave-one-family-out: the minimum, each value's accuracy, and the skills of a value
    that fall short of 90 %."""
    if not g['values']:
        return [f'leave-one-family-out: n/a ({g["note"]})']

    def acc(v: dict) -> str:
        return f'{100 * v["accuracy"]:.1f} %' if v['accuracy'] is not None else 'n/a'

    lines = [
        'leave-one-family-out (each value held out, trained on the windows without it): '
        + (
            f'minimum {100 * g["minimum"]:.2f} % ({g["minimum_value"]})'
            if g['minimum'] is not None
            else 'n/a'
        )
        + f'; {g["n_plain"]} plain windows ('
        + ', '.join(f'{n}: {acc(v)} of {v["n"]}' for n, v in g['values'].items())
        + ')'
    ]
    for n, v in g['values'].items():
        lines += [f'  {n}:' + line[1:] for line in _short_skills(v)]
    return lines


def _short_skills(g: dict, goal: float = 0.9) -> list[str]:
    """One line per skill recognised below `goal` in a generalisation split: its recall and
    what its windows were taken for (its row of the confusion matrix)."""
    out = []
    skills = g.get('skills', [])
    for i, s in enumerate(skills):
        rec = g.get('recall', {}).get(s)
        if rec is None or rec >= goal:
            continue
        row = g['confusion'][i]
        taken = sorted(
            ((n, skills[j]) for j, n in enumerate(row) if j != i and n), key=lambda t: -t[0]
        )
        out.append(
            f'  {s} {100 * rec:.1f} % of {sum(row)}: taken for '
            + (', '.join(f'{o} {n}' for n, o in taken) or 'nothing else')
        )
    return out


def figures(r: dict, out_dir) -> list:
    """Confusion matrix (Fig. 9c), MI scores (Fig. 5), k-best accuracy (Fig. 6) as PNG."""
    from pathlib import Path

    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    cv = r['cross_validation']
    cm = np.array(cv['confusion'], dtype=float)
    norm = cm / np.maximum(cm.sum(axis=1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    ax.imshow(norm, cmap='Blues', vmin=0, vmax=1)
    for i in range(len(cm)):
        for j in range(len(cm)):
            ax.text(
                j,
                i,
                f'{norm[i, j]:.2f}',
                ha='center',
                va='center',
                fontsize=8,
                color='white' if norm[i, j] > 0.6 else 'black',
            )
    ax.set_xticks(range(len(cm)), cv['skills'], rotation=45, ha='right')
    ax.set_yticks(range(len(cm)), cv['skills'])
    ax.set_xlabel('predicted')
    ax.set_ylabel('true')
    ax.set_title(f'{cv["folds"]}-fold CV, accuracy {100 * cv["accuracy"]:.2f} %')
    fig.tight_layout()
    written.append(out / 'confusion.png')
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    names = list(r['mutual_information'])
    vals = np.array(list(r['mutual_information'].values()))
    fig, ax = plt.subplots(figsize=(9, 3.8))
    ax.bar(range(len(vals)), vals, color='tab:blue')
    ax.set_xticks(
        range(len(vals)), [f'{i} {n}' for i, n in enumerate(names)], rotation=90, fontsize=7
    )
    ax.set_ylabel('mutual information score')
    ax.set_title('Feature scores (Table I ids)')
    fig.tight_layout()
    written.append(out / 'mutual_information.png')
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    if 'k_best' in r:
        kb = r['k_best']
        fig, ax = plt.subplots(figsize=(6.4, 3.8))
        ax.plot([d['k'] for d in kb], [100 * d['accuracy'] for d in kb], 'o-')
        ax.set_xlabel('k best features by mutual information')
        ax.set_ylabel(f'{cv["folds"]}-fold accuracy [%]')
        ax.grid(alpha=0.3)
        ax.set_title('Accuracy over the k best features')
        fig.tight_layout()
        written.append(out / 'k_best.png')
        fig.savefig(written[-1], dpi=110)
        plt.close(fig)
    return written


def run(args: argparse.Namespace) -> int:
    import json

    from ..core.recognition.model import SkillModel
    from ..core.recognition.model_file import ModelError

    if args.folds < 2:
        raise CliError(f'--folds must be at least 2, got {args.folds}')
    model = None
    if args.model:
        try:
            model = SkillModel.load(args.model)
        except ModelError as e:
            raise CliError(str(e)) from None
    tw = load_windows(args.dataset, args.rate, args.skip_bad, quiet=args.json)
    try:
        r = evaluate(tw, model.C_ if model else None, model, args.folds, not args.no_k_best)
    except ValueError as e:
        raise CliError(f'{args.dataset}: {e}') from None
    if args.figures:
        r['figures'] = [str(p) for p in figures(r, args.figures)]
    print(json.dumps(r, indent=1) if args.json else report_text(r))
    return 0
