"""What the corrections store (core/recognition/corrections.py) keeps about model versions,
for a rollback: which rows each retraining was trained on, and the row ranges a rollback
left out. Functions on the store's SQLite connection, called with the store's lock held.

A version's training set is "the latest verdict per window among rows up to `up_to`,
outside the excluded ranges of its time, unless that verdict is a withdrawal". Rolling
back to a version makes its excluded ranges, plus every row stored after it, the current
exclusion: the next retraining is trained on that version's training set again, under a
new version number (versions never go back). Nothing is deleted: a later verdict on a
window counts again.
"""

from __future__ import annotations

import json
import sqlite3
import time


def excluded(db: sqlite3.Connection) -> list[tuple[int, int]]:
    """The row-id ranges (lo, hi] that rollbacks left out, as the meta table keeps them."""
    row = db.execute("SELECT value FROM meta WHERE key='excluded'").fetchone()
    return [] if row is None else [(int(lo), int(hi)) for lo, hi in json.loads(row[0])]


def counted_sql(db: sqlite3.Connection, up_to_id: int | None, withdrawals: bool = True) -> str:
    """A SELECT of the row ids training uses, rows up to `up_to_id` (None: all);
    `withdrawals` false for a schema 1 store read as it is (it has none)."""
    limit = int(up_to_id) if up_to_id is not None else 2**62
    outside = ''.join(f' AND NOT (id > {lo} AND id <= {hi})' for lo, hi in excluded(db))
    latest = (
        f'SELECT MAX(id) FROM corrections WHERE id <= {limit}{outside} '
        'GROUP BY window_id, window_start_ns'
    )
    if not withdrawals:
        return latest
    return f'SELECT id FROM corrections WHERE NOT withdrawn AND id IN ({latest})'


def _transaction(db: sqlite3.Connection, *statements: tuple[str, tuple]) -> None:
    db.execute('BEGIN IMMEDIATE')
    try:
        for sql, args in statements:
            db.execute(sql, args)
        db.execute('COMMIT')
    except BaseException:
        if db.in_transaction:
            db.execute('ROLLBACK')
        raise


def record_version(db: sqlite3.Connection, version: int, up_to_id: int) -> None:
    """Note a new version's training set, and the version as the high-water mark."""
    _transaction(
        db,
        (
            'INSERT OR REPLACE INTO versions VALUES (?, ?, ?, ?)',
            (int(version), int(up_to_id), json.dumps(excluded(db)), time.time()),
        ),
        ('INSERT OR REPLACE INTO meta VALUES (?, ?)', ('model_version', str(int(version)))),
    )


def versions(db: sqlite3.Connection) -> list[int]:
    return [int(r[0]) for r in db.execute('SELECT version FROM versions ORDER BY version')]


def roll_back_to(db: sqlite3.Connection, version: int) -> int:
    """Exclude every row stored after `version` was made (0: every row), on top of the
    ranges excluded when it was made. Returns the last row id covered; KeyError for a
    version the store never made."""
    if version == 0:
        up_to, before = 0, []
    else:
        row = db.execute(
            'SELECT up_to, excluded FROM versions WHERE version=?', (int(version),)
        ).fetchone()
        if row is None:
            raise KeyError(version)
        up_to, before = int(row[0]), [(int(lo), int(hi)) for lo, hi in json.loads(row[1])]
    last = int(db.execute('SELECT COALESCE(MAX(id), 0) FROM corrections').fetchone()[0])
    ranges = before + ([(up_to, last)] if last > up_to else [])
    _transaction(
        db, ('INSERT OR REPLACE INTO meta VALUES (?, ?)', ('excluded', json.dumps(ranges)))
    )
    return last
