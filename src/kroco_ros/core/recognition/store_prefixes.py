"""The corrections' early-recognition prefixes, as a retraining takes them from the store
(core/recognition/corrections.py, schema 3's `prefixes` column; issue 22).

A correction's window is cut into the training prefixes (prefix.py `prefix_rows`) once,
when the classifier stores it, and their features are kept beside it, so a retraining
reads a few kB per correction instead of its window (a 1 kHz window is some 0.35 MB).
A row without them (stored before schema 3, imported, or of another feature definition
than this kroco_ros's) is cut from its window when a retraining first needs it, and the
rows are written back in one transaction, so that happens once; if the store refuses
the write they are kept in memory only. The rows are those training uses
(`CorrectionStore.training_set`'s: the latest verdict per window, none withdrawn or
rolled back), each prefix with the teacher's skill.
"""

from __future__ import annotations

import sqlite3

import numpy as np

from .features import N_FEATURES
from .prefix import prefix_rows
from .store_rows import DamagedRow, checked, pack, skill_of, window_of


def prefix_set(store, up_to_id: int | None = None) -> tuple[np.ndarray, list[str]]:
    """(prefix features (m, N_FEATURES), skills) of the corrections `training_set(up_to_id)`
    holds. A row that cannot be read is left out here (training_set records it). Each
    row's prefixes are read from the store once and then kept by it (`_prefix_memo`: a
    stored row never changes), so a retraining reads only the rows stored since the last."""
    with store._lock:
        rows = store._db.execute(
            'SELECT id, skill FROM corrections WHERE id IN ('
            f'{store._counted_sql(up_to_id)}) ORDER BY id'
        ).fetchall()
    memo: dict[int, np.ndarray] = store._prefix_memo
    missing = [int(i) for i, _ in rows if i not in memo]
    cut = []
    for start in range(0, len(missing), 10_000):  # under SQLite's limit of terms
        ids = ','.join(map(str, missing[start : start + 10_000]))
        with store._lock:
            blobs = store._db.execute(
                f'SELECT id, prefixes FROM corrections WHERE id IN ({ids})'
            ).fetchall()
        for row_id, blob in blobs:
            P = _stored(blob)
            if P is None:
                try:
                    P = prefix_rows(window_of(store._samples(row_id)))
                    cut.append((row_id, P))
                except (DamagedRow, TypeError, ValueError):  # no window to cut: none
                    P = np.empty((0, N_FEATURES))  # (its features still count)
            memo[row_id] = P
    if cut:
        _write_back(store, cut)
    parts, skills = [], []
    for row_id, skill in rows:
        try:
            s = skill_of(skill)
        except DamagedRow:
            continue
        P = memo.get(row_id)
        if P is not None:
            parts.append(P)
            skills += [s] * len(P)
    return (np.vstack(parts) if parts else np.empty((0, N_FEATURES))), skills


def _stored(blob) -> np.ndarray | None:
    """A row's kept prefix features, or None when they must be cut (none kept, damaged,
    or of another feature definition: another width)."""
    if blob is None:
        return None
    try:
        return checked(blob, 'prefixes', (None, N_FEATURES))
    except DamagedRow:
        return None


def _write_back(store, cut: list[tuple[int, np.ndarray]]) -> None:
    """Keep the prefixes cut now beside their rows, in one transaction; if the store
    refuses, they are kept in memory only (cut again after a restart)."""
    db = store._db
    with store._lock:
        try:
            db.execute('BEGIN IMMEDIATE')
            db.executemany(
                'UPDATE corrections SET prefixes=? WHERE id=?',
                [(pack(P), int(row_id)) for row_id, P in cut],
            )
            db.execute('COMMIT')
        except sqlite3.Error:
            if db.in_transaction:
                db.execute('ROLLBACK')
