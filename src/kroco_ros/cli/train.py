"""`kroco train DATASET -o MODEL`: train the skill model on a KROCO-layout dataset.

Every entry is segmented, its contact window measured (Table I) and the SVM's C chosen
by 5-fold cross-validation (paper Sec. IV-D), unless `--C` fixes it.
"""

from __future__ import annotations

import argparse

from . import CliError
from .options import add_dataset_arguments, load_windows


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('dataset', help='KROCO-layout HDF5 file (/data/<i> N x 15 at 50 Hz)')
    parser.add_argument('-o', '--output', required=True, help='model file to write (.npz)')
    parser.add_argument(
        '--C',
        type=float,
        dest='c',
        help='SVM regularisation; default: chosen by 5-fold CV over 1, 10, 100, 1000',
    )
    add_dataset_arguments(parser)
    parser.add_argument(
        '--corrections',
        metavar='STORE',
        default=None,
        help="also train on the teacher's corrections in this store (corrections.sqlite; "
        'the latest verdict on each window, with its features as labelled)',
    )
    parser.add_argument('--quiet', action='store_true', help='print only errors')


def _sha1(path: str) -> str:
    import hashlib

    h = hashlib.sha1()
    with open(path, 'rb') as f:
        for block in iter(lambda: f.read(1 << 20), b''):
            h.update(block)
    return h.hexdigest()


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    import numpy as np

    from ..core.recognition.model import SkillModel

    tw = load_windows(args.dataset, args.rate, args.skip_bad, args.quiet)
    Z, skills, trained_on = tw.features, list(tw.skills), Path(args.dataset).name
    groups = list(tw.environments)
    if args.corrections:
        from ..core.recognition.corrections import CorrectionStore, StoreError

        try:
            store = CorrectionStore(args.corrections, readonly=True)
        except StoreError as e:
            raise CliError(str(e)) from None
        Zc, sc = store.training_set()
        store.close()
        Z, skills = np.vstack([Z, Zc]), skills + sc
        groups += ['correction'] * len(sc)
        trained_on += f' + {len(sc)} corrections'
        if not args.quiet:
            print(f'{len(sc)} corrections from {args.corrections}')
    t0 = time.perf_counter()
    model = SkillModel(
        C=args.c,
        trained_on=trained_on,
        extra_metadata={
            'dataset_sha1': _sha1(args.dataset),
            'dataset_entries': tw.n_entries,
            'entries_skipped': len(tw.skipped),
            'entries_with_several_windows': len(tw.several),
        },
    ).fit(Z, skills, groups)
    elapsed = time.perf_counter() - t0
    asking = _ask_calibration(model, groups)
    from ..core.recognition.prefix import Prefixes

    # Early recognition's training prefixes, from the dataset's windows (core/recognition/prefix.py).
    model._with_prefixes(Prefixes.of(tw.windows, tw.skills))
    try:
        model.save(args.output)
    except OSError as e:
        raise CliError(f'{args.output}: cannot write the model ({e.strerror or e})') from None
    if not args.quiet:
        print(tw.summary())
        search = model.c_search_
        if search:
            scores = ', '.join(f'C={float(c):g}: {a:.4f}' for c, a in search['cv_accuracy'].items())
            print(f'C = {model.C_:g} by 5-fold CV ({scores})')
        print(
            f'trained on {model.n_training_windows_} windows, {len(model.classes_)} skills '
            f'({", ".join(model.classes_)}) in {elapsed:.2f} s (incl. C search)'
        )
        if asking:
            print(
                f'ask below confidence {asking["ask_below"]:.2f}: on {asking["held_out"]} it '
                f'catches {asking["wrong_caught"]:.0%} of the wrong labels and asks '
                f'{asking["right_asked"]:.0%} of the right ones'
            )
        assert model.prefixes_ is not None
        print(
            f'early recognition: {len(model.prefixes_.skills)} prefixes of the '
            f'{len(tw.skills)} dataset windows'
        )
        print(f'wrote {args.output}')
    return 0


def _ask_calibration(model, groups: list[str]) -> dict | None:
    """Choose the model's ask threshold on held-out groups (core/recognition/asking.py)
    and keep it in its metadata; None when the data has fewer than two groups."""
    from ..core.recognition.asking import ask_threshold, held_out_labels

    if len(set(groups)) < 2:
        return None
    held_out = held_out_labels(model.training_features_, model.training_skills_, groups, model.C_)
    asking = ask_threshold(*held_out)
    model.extra_metadata = dict(
        model.extra_metadata or {}, ask_below=asking['ask_below'], ask_calibration=asking
    )
    return asking
