"""`kroco corrections export -o FILE.h5`: the teacher's corrections as a KROCO-layout dataset.

Reads the classifier's store (read-only, so also while a classifier runs) and writes
every correction, resampled to 50 Hz by the one resampler, with its window id, the label
it corrected, the model version that labelled it and its features as entry attributes.
"""

from __future__ import annotations

import argparse

from . import CliError


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest='action', metavar='ACTION', required=True)
    e = sub.add_parser('export', help='write the corrections as a KROCO-layout dataset')
    e.add_argument('-o', '--output', required=True, help='dataset file to write (.h5)')
    e.add_argument(
        '--store',
        default=None,
        help='corrections store (default: $XDG_DATA_HOME/kroco_ros/corrections.sqlite)',
    )
    s = sub.add_parser('info', help='how many corrections the store holds, per skill')
    s.add_argument('--store', default=None, help='corrections store (default as for export)')


def run(args) -> int:
    import collections

    from ..core.recognition.corrections import CorrectionStore, StoreError, default_store_path
    from ..core.recognition.store_rows import damaged_text

    path = args.store or str(default_store_path())
    try:
        store = CorrectionStore(path, readonly=True)
    except StoreError as e:
        raise CliError(str(e)) from None
    try:
        if args.action == 'info':
            # With their windows: a row whose window cannot be read is counted as damaged.
            counts = collections.Counter(c.skill for c in store.corrections())
            print(f'{path}: {sum(counts.values())} corrections')
            for skill, n in sorted(counts.items()):
                print(f'  {skill}: {n}')
            if store.damaged:
                print(damaged_text(store.damaged, 'not counted'))
            return 0
        try:
            n = store.export(args.output)
        except OSError as e:
            raise CliError(f'{args.output}: cannot write the dataset ({e.strerror or e})') from None
        print(f'wrote {n} corrections from {path} to {args.output}')
        if store.damaged:
            print(damaged_text(store.damaged, 'not exported'))
        return 0
    finally:
        store.close()
