"""The corrections store's datasets (core/recognition/corrections.py): a `corrections.h5`
of the earlier format read in as rows, and the corrections written out as a KROCO-layout
dataset (`kroco corrections export`)."""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

from ..samples import KROCO_RATE_HZ, resample
from .store_rows import INSERT, StoredCorrection, pack, window_to_array


def import_legacy(store, legacy: Path) -> None:
    """Import an earlier format's dataset into a CorrectionStore once (a meta key records
    the file's size and time); a problem is added to the store's `warning`."""
    st = legacy.stat()
    key = f'imported:{legacy.name}:{st.st_size}:{int(st.st_mtime)}'
    if store.meta(key) is not None:
        return
    rows, problem = legacy_rows(legacy)
    if problem:
        store.warning = (store.warning + '; ' if store.warning else '') + problem
        return
    with store._lock:
        store._db.execute('BEGIN IMMEDIATE')
        store._db.executemany(INSERT, rows)
        store._db.execute('INSERT OR REPLACE INTO meta VALUES (?, ?)', (key, str(len(rows))))
        store._db.execute('COMMIT')
    store.imported = len(rows)


def legacy_rows(legacy: Path) -> tuple[list[tuple], str]:
    """(store rows, '') of an earlier format's dataset, or ([], why it cannot be read)."""
    from .dataset import DatasetError, read_dataset
    from .features import extract

    try:
        items = read_dataset(legacy).interactions
    except DatasetError as e:
        return [], f'{legacy} (earlier format) could not be read, not imported: {e}'
    mtime = legacy.stat().st_mtime
    rows = []
    for it in items:
        w = it.samples
        try:
            z = extract(w)
        except ValueError:
            continue
        a = it.attrs
        predicted = str(a.get('predicted', ''))
        rows.append(
            (
                int(a.get('window_id', 0)),
                int(round(float(w.t[0]) * 1e9)),
                0,
                it.skill,
                predicted,
                int(predicted == it.skill),
                int(a.get('model_version', 0)),
                mtime,
                pack(z),
                pack(window_to_array(w)),
                '',
                0,
                None,  # prefixes: cut when a retraining first needs them
            )
        )
    return rows, ''


def export_corrections(corrections: Iterable[StoredCorrection], path: str | os.PathLike) -> int:
    """Write corrections (with their windows) as a KROCO-layout dataset, atomically; the
    number of entries."""
    from .dataset import Interaction, write_dataset

    items: list[Interaction] = []
    for c in corrections:
        assert c.window is not None  # asked for with its window
        items.append(
            Interaction(
                key=str(len(items)),
                skill=c.skill,
                samples=resample(c.window, KROCO_RATE_HZ),
                tool='',
                environment='',
                attrs={
                    'source': 'correction',
                    'window_id': c.window_id,
                    'predicted': c.predicted,
                    'confirmed': int(c.confirmed),
                    'model_version': c.model_version,
                    'correction_stamp_ns': c.stamp_ns,
                    'duration': float(c.window.duration),
                    'features': json.dumps(c.features.tolist()),
                    'teacher': c.teacher,
                },
            )
        )
    write_dataset(path, items, attrs={'kind': 'kroco_ros corrections'})
    return len(items)
