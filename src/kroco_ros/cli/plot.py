"""`kroco plot DATASET -o DIR`: force, torque and position over time, contact shaded.

One PNG per skill (the first demonstrations of it), like the paper's Fig. 4: the contact
windows the segmenter cuts are shaded grey; where the dataset records the teacher's
ground truth (simulated data), its start and end are dashed lines.
"""

from __future__ import annotations

import argparse
import sys

from . import CliError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('dataset', help='KROCO-layout HDF5 file')
    parser.add_argument(
        '-o',
        '--output',
        required=True,
        metavar='DIR',
        help='directory for the PNG files (made if missing)',
    )
    parser.add_argument(
        '--skills',
        nargs='+',
        default=None,
        metavar='SKILL',
        help='skills to plot (default: every skill in the dataset)',
    )
    parser.add_argument(
        '-n',
        '--per-skill',
        type=int,
        default=3,
        metavar='N',
        help='demonstrations per skill, one column each (default: 3)',
    )
    parser.add_argument('--rate', type=float, default=50.0, help='dataset sample rate [Hz]')


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..core.recognition.dataset import DatasetError, read_dataset
    from ..core.skills import UnknownSkillError, skill_id

    if args.per_skill < 1:
        raise CliError(f'--per-skill must be at least 1, got {args.per_skill}')
    try:
        wanted = None if args.skills is None else [skill_id(s) for s in args.skills]
    except UnknownSkillError as e:
        raise CliError(str(e)) from None
    try:
        ds = read_dataset(args.dataset, rate_hz=args.rate)
    except DatasetError as e:
        raise CliError(str(e)) from None
    if not ds.interactions:
        why = f'/data/{ds.skipped[0][0]}: {ds.skipped[0][1]}' if ds.skipped else 'no entries'
        raise CliError(f'{args.dataset}: nothing to plot ({why})')
    for key, why in ds.skipped:
        print(f'skipped {args.dataset}: /data/{key}: {why}', file=sys.stderr)
    by_skill: dict[str, list] = {}
    for it in ds.interactions:
        by_skill.setdefault(it.skill, []).append(it)
    skills = wanted or list(by_skill)
    missing = [s for s in skills if s not in by_skill]
    if missing:
        raise CliError(f'{args.dataset}: no demonstrations of {", ".join(missing)}')
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    for s in skills:
        path = out / f'{s}.png'
        plot_skill(s, by_skill[s][: args.per_skill], path)
        print(f'wrote {path}')
    return 0


def plot_skill(skill: str, interactions: list, path) -> None:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    from ..core.recognition.segmentation import SegmentationParams, segment_indices
    from ..core.skills import KROCO_LABEL_STRINGS

    params = SegmentationParams()
    n = len(interactions)
    fig, axes = plt.subplots(3, n, figsize=(4.2 * n, 7.0), sharex='col', squeeze=False)
    colours = ('tab:red', 'tab:green', 'tab:blue')
    for j, it in enumerate(interactions):
        x = it.samples
        t = x.t - x.t[0]
        p = x.position - x.position[0]
        rows = (
            (x.force, 'force [N]', ('fx', 'fy', 'fz'), params.force_threshold),
            (x.torque, 'torque [Nm]', ('mx', 'my', 'mz'), params.torque_threshold),
            (p * 100.0, 'position - start [cm]', ('x', 'y', 'z'), None),
        )
        windows = segment_indices(x.t, x.force, x.torque, params)
        for i, (v, label, names, thr) in enumerate(rows):
            ax = axes[i, j]
            for a, b in windows:
                ax.axvspan(t[a], t[b - 1], color='0.85', zorder=0)
            for k in range(3):
                ax.plot(t, v[:, k], color=colours[k], lw=1.0, label=names[k])
            if thr is not None:
                ax.plot(t, np.linalg.norm(v, axis=1), color='k', lw=1.2, label='norm')
                ax.axhline(thr, color='k', ls=':', lw=0.8)
            for key in ('contact_start', 'contact_end'):
                if key in it.attrs:
                    ax.axvline(float(it.attrs[key]), color='0.4', ls='--', lw=0.8)
            if j == 0:
                ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            if j == n - 1:
                ax.legend(loc='upper right', fontsize=7, ncol=2)
        axes[0, j].set_title(f'/data/{it.key}: {it.tool} on {it.environment}', fontsize=9)
        axes[2, j].set_xlabel('time [s]')
    fig.suptitle(
        f'{KROCO_LABEL_STRINGS[skill]}: contact windows shaded (segmenter), '
        f'ground truth dashed, thresholds dotted',
        fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
