"""How the corrections store keeps its rows (core/recognition/corrections.py): the
SQLite schema, arrays packed as .npy bytes, and each stored value read back checked, so a
row that was overwritten or damaged is a `DamagedRow` with its reason, not a traceback
somewhere in training. Also what the store's path may hold before it is opened."""

from __future__ import annotations

import dataclasses
import io
import os
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..samples import KROCO_COLUMNS, Samples
from ..skills import skill_id
from .features import N_FEATURES, N_TABLE_I

#: 1: corrections, windows, meta. 2: who judged (`teacher`), withdrawals (`withdrawn`: the
#: row takes back the window's earlier verdict; it holds no features or samples), and the
#: `versions` each retraining made (what rows they hold) for a rollback. 3: `prefixes`,
#: the features of the corrected window's early-recognition prefixes, cut once when the
#: correction is stored (NULL: not cut yet, as in every row stored before; cut when a
#: retraining first needs them and written back: store_prefixes.py). A store of an
#: older version is migrated in place when opened (columns added, nothing rewritten).
SCHEMA_VERSION = 3


class StoreError(Exception):
    """The corrections store cannot be used (one clear line)."""


class StoreBusyError(StoreError):
    """Another process holds the store."""


class DamagedRow(ValueError):
    """One stored row cannot be read (the reason, one line)."""


SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS corrections (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    window_id INTEGER NOT NULL,
    window_start_ns INTEGER NOT NULL,
    stamp_ns INTEGER NOT NULL,
    skill TEXT NOT NULL,
    predicted TEXT NOT NULL,
    confirmed INTEGER NOT NULL,
    model_version INTEGER NOT NULL,
    received REAL NOT NULL,
    features BLOB NOT NULL,
    samples BLOB NOT NULL,
    teacher TEXT NOT NULL DEFAULT '',
    withdrawn INTEGER NOT NULL DEFAULT 0,
    prefixes BLOB
);
CREATE TABLE IF NOT EXISTS windows (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    window_id INTEGER NOT NULL UNIQUE,
    skill TEXT NOT NULL,
    model_version INTEGER NOT NULL,
    features BLOB NOT NULL,
    samples BLOB NOT NULL
);
CREATE TABLE IF NOT EXISTS versions (
    version INTEGER PRIMARY KEY,
    up_to INTEGER NOT NULL,
    excluded TEXT NOT NULL,
    made REAL NOT NULL
);
"""

#: What turns a store of each older schema version into the next one.
MIGRATIONS = {
    1: (
        "ALTER TABLE corrections ADD COLUMN teacher TEXT NOT NULL DEFAULT ''",
        'ALTER TABLE corrections ADD COLUMN withdrawn INTEGER NOT NULL DEFAULT 0',
    ),
    2: ('ALTER TABLE corrections ADD COLUMN prefixes BLOB',),
}


def migrate(db: sqlite3.Connection, version: int) -> None:
    """Bring a store of schema `version` to SCHEMA_VERSION in one transaction (the
    tables SCHEMA adds are made by its CREATE ... IF NOT EXISTS); StoreError for a
    store made by a newer kroco_ros, which is left as it is."""
    if version > SCHEMA_VERSION:
        raise StoreError(
            f'a corrections store of schema version {version}, made by a newer kroco_ros '
            f'(this one reads up to {SCHEMA_VERSION})'
        )
    db.execute('BEGIN IMMEDIATE')
    try:
        for v in range(version, SCHEMA_VERSION):
            for statement in MIGRATIONS[v]:
                db.execute(statement)
        db.execute("INSERT OR REPLACE INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
        db.execute('COMMIT')
    except BaseException:
        if db.in_transaction:
            db.execute('ROLLBACK')
        raise


def pack(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(a), allow_pickle=False)
    return buf.getvalue()


def unpack(b: bytes) -> np.ndarray:
    return np.load(io.BytesIO(b), allow_pickle=False)


def checked(
    blob, what: str, shape: tuple[int | None, ...], nan_ok: tuple[int, ...] = ()
) -> np.ndarray:
    """A stored float64 array of `shape` (None: any length), finite (NaN allowed in the
    last axis' columns `nan_ok`), or DamagedRow."""
    if not isinstance(blob, bytes):
        raise DamagedRow(f'{what}: not an array ({type(blob).__name__})')
    try:
        a = unpack(blob)
    except (ValueError, OSError, EOFError) as e:
        raise DamagedRow(f'{what}: not an array ({str(e).splitlines()[0][:80]})') from None
    if a.dtype != np.float64:
        raise DamagedRow(f'{what}: {a.dtype} values, not float64')
    if a.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, a.shape)):
        raise DamagedRow(f'{what}: shape {a.shape}, not {tuple(n or "n" for n in shape)}')
    bad = ~np.isfinite(a)
    if nan_ok:
        bad[..., nan_ok] &= ~np.isnan(a[..., nan_ok])
    if bad.any():
        raise DamagedRow(f'{what}: values that are not finite')
    return a


@dataclass(frozen=True)
class StoredCorrection:
    id: int  # row id: the order corrections were stored in
    window_id: int
    stamp_ns: int  # the correction's header stamp
    skill: str
    predicted: str  # the label the teacher judged
    confirmed: bool  # the same skill as the label
    model_version: int  # the model version that labelled the window
    received: float  # wall clock [s] when stored
    features: np.ndarray  # (33,) as labelled (an earlier definition's measured again)
    window: Samples | None  # None when only features were asked for
    teacher: str = ''  # who judged ('' when nobody was named)


_WIDTH = 1 + KROCO_COLUMNS.index('gripper_width')  # after the time column


def features_of(blob, samples=None, memo: dict | None = None, key=None) -> np.ndarray:
    """A row's features as labelled. Features of an earlier definition (a finite vector of
    Table I's 30: stored before features 30-32 were added) are measured again from the row's
    window, `samples` (its blob, or a callable returning it), which is what they were
    measured from, and kept in `memo[key]`; without a readable window such a row is damaged."""
    if memo is not None and key in memo:
        return memo[key]
    try:
        return checked(blob, 'features', (N_FEATURES,))
    except DamagedRow:
        if samples is None or not _earlier_features(blob):
            raise
    from .features import extract

    window = window_of(samples() if callable(samples) else samples)
    try:
        z = extract(window)
    except ValueError as e:
        raise DamagedRow(f'features: an earlier definition, not measurable again ({e})') from None
    if memo is not None:
        memo[key] = z
    return z


def _earlier_features(blob) -> bool:
    try:
        a = unpack(blob)
    except (TypeError, ValueError, OSError, EOFError):
        return False
    ok = a.dtype == np.float64 and a.shape == (N_TABLE_I,)
    return bool(ok and np.isfinite(a).all())


def window_of(blob) -> Samples:
    # An unknown grasp stores its width as NaN (GripperState.UNKNOWN); nothing else may be.
    a = checked(blob, 'window', (None, 1 + len(KROCO_COLUMNS)), nan_ok=(_WIDTH,))
    if len(a) < 2 or np.any(np.diff(a[:, 0]) <= 0):
        raise DamagedRow('window: sample times not increasing')
    return array_to_window(a)


def skill_of(value) -> str:
    try:
        return skill_id(str(value))
    except ValueError:
        raise DamagedRow(f'skill {str(value)[:40]!r}: not a skill') from None


def window_to_array(w: Samples) -> np.ndarray:
    return np.column_stack([w.t, w.to_kroco()])


def array_to_window(a: np.ndarray) -> Samples:
    return dataclasses.replace(Samples.from_kroco(a[:, 1:]), t=a[:, 0].copy())


_SQLITE_MAGIC = b'SQLite format 3\x00'
_OUR_TABLES = {'meta', 'corrections', 'windows', 'versions', 'sqlite_sequence'}


def not_a_store(path: Path) -> str:
    """Why the path cannot be a corrections store ('' when it can: one, or nothing yet)."""
    if path.is_dir():
        return 'a directory, not a corrections store'
    try:
        with open(path, 'rb') as f:
            head = f.read(len(_SQLITE_MAGIC))
    except FileNotFoundError:
        return ''
    except OSError as e:
        return f'cannot be read ({e.strerror or e})'
    if head and head != _SQLITE_MAGIC:
        return 'not a corrections store (not an SQLite database)'
    return ''


def check_tables(db: sqlite3.Connection) -> None:
    """StoreError for an SQLite database of something else (never moved aside)."""
    names = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    if (names and not ('corrections' in names and 'meta' in names)) or names - _OUR_TABLES:
        raise StoreError('an SQLite database, but not a corrections store')


INSERT = (
    'INSERT INTO corrections (window_id, window_start_ns, stamp_ns, skill, predicted, '
    'confirmed, model_version, received, features, samples, teacher, withdrawn, prefixes) '
    'VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?)'
)


def move_aside(path: Path) -> Path:
    """Rename an unreadable store (and its -wal, -shm) to a new, unique name beside it."""
    stamp = time.strftime('%Y%m%dT%H%M%S')
    n = 0
    while True:
        aside = path.with_name(f'{path.name}.unreadable-{stamp}' + (f'-{n}' if n else ''))
        if not aside.exists():
            break
        n += 1
    os.rename(path, aside)  # the same directory: atomic, nothing copied
    for ext in ('-wal', '-shm'):
        side = Path(str(path) + ext)
        if side.exists():
            os.rename(side, str(aside) + ext)
    return aside


def damaged_text(damaged: dict[int, str], what: str, first: int = 5) -> str:
    """One line on damaged rows: how many, the first few ids with their reasons."""
    ids = sorted(damaged)
    listed = '; '.join(f'row {i}: {damaged[i]}' for i in ids[:first])
    more = f'; and {len(ids) - first} more' if len(ids) > first else ''
    n = len(ids)
    return (
        f'{n} stored correction{"s" if n != 1 else ""} cannot be read, kept in the store '
        f'and {what} ({listed}{more})'
    )


def keep_window(db: sqlite3.Connection, row: tuple, keep: int) -> None:
    """Insert a labelled window's row (window_id, skill, model_version, features, samples)
    into the windows table and keep only the last `keep`; committed without an fsync."""
    db.execute('PRAGMA synchronous=NORMAL')
    try:
        db.execute('BEGIN IMMEDIATE')
        db.execute(
            'INSERT OR REPLACE INTO windows (window_id, skill, model_version, features, samples) '
            'VALUES (?,?,?,?,?)',
            row,
        )
        db.execute(
            'DELETE FROM windows WHERE seq NOT IN '
            '(SELECT seq FROM windows ORDER BY seq DESC LIMIT ?)',
            (int(keep),),
        )
        db.execute('COMMIT')
    except BaseException:
        if db.in_transaction:
            db.execute('ROLLBACK')
        raise
    finally:
        db.execute('PRAGMA synchronous=FULL')


def kept_windows(
    db: sqlite3.Connection, last: int
) -> list[tuple[int, Samples, np.ndarray, str, int]]:
    """The last `last` kept windows, oldest first; one that cannot be read is left out (it
    is only no longer correctable)."""
    rows = db.execute(
        'SELECT window_id, samples, features, skill, model_version FROM windows '
        'ORDER BY seq DESC LIMIT ?',
        (int(last),),
    ).fetchall()
    out = []
    for r in reversed(rows):
        try:
            w = window_of(r[1])
            out.append((int(r[0]), w, features_of(r[2], r[1]), skill_of(r[3]), int(r[4])))
        except (DamagedRow, TypeError, ValueError):
            continue
    return out
