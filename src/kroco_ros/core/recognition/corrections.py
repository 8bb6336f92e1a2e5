"""The teacher's corrections: an append-only store, durable before the receipt is sent.

One SQLite database (the standard library's sqlite3) in WAL mode with synchronous=FULL:
adding a correction appends one row and fsyncs the log, so it costs the same with 10 or
10,000 stored, and a kill at any moment leaves every committed row readable (SQLite's
own recovery replays or drops the log tail). Each row keeps the window as it was
labelled (its samples at their own rate: nothing the teacher judged is lost, an export
can resample it) and its features as labelled (retraining does not featurise every
window again; an earlier definition's features are measured again from the window), and
the features of its early-recognition prefixes, cut once (store_prefixes.py, schema 3).

What the path holds is checked before anything is written: a directory, or a file that
is not a corrections store (a model, another SQLite database), is refused with
`StoreError` and left as it is. A store of ours that cannot be read is moved aside under
a new, unique name and a new one is started (`warning` says where it went); it is never
overwritten. A row that cannot be read (its features or window overwritten, an unknown
skill) is a `damaged` row: kept as it is, left out of training and export, reported by
id with its reason, while every other row goes on being used. A classifier holds an
exclusive lock on the store for as long as it is open, so a second one pointed at the
same store is refused with `StoreBusyError` instead of interleaving writes. A
`corrections.h5` of the earlier format (a KROCO-layout dataset) found beside the store is
imported once (its entries keep their 50 Hz rows; the file itself is left in place).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import sqlite3
import threading
import time
from collections.abc import Iterator, Mapping
from functools import partial
from pathlib import Path

import numpy as np

from ..samples import Samples
from ..skills import skill_id
from . import store_versions
from .features import N_FEATURES
from .store_rows import (
    INSERT,
    SCHEMA,
    SCHEMA_VERSION,
    DamagedRow,
    StoreBusyError,
    StoredCorrection,
    StoreError,
    check_tables,
    features_of,
    keep_window,
    kept_windows,
    migrate,
    move_aside,
    not_a_store,
    pack,
    skill_of,
    window_of,
    window_to_array,
)


def default_data_dir(environ: Mapping[str, str] | None = None) -> Path:
    """Where the classifier keeps what it learns: $XDG_DATA_HOME/kroco_ros
    (~/.local/share/kroco_ros), in `environ` (default: this process's environment)."""
    env = os.environ if environ is None else environ
    base = env.get('XDG_DATA_HOME') or os.path.expanduser('~/.local/share')
    return Path(base) / 'kroco_ros'


def default_store_path(environ: Mapping[str, str] | None = None) -> Path:
    return default_data_dir(environ) / 'corrections.sqlite'


#: What a store of schema 1, read as it is (read-only), has for the teacher and withdrawn
#: columns: nobody named, no withdrawals.
_SCHEMA_1_COLUMNS = "'', 0"


class CorrectionStore:
    """The corrections of one classifier. Thread-safe; every method is a short transaction."""

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        legacy_h5: str | os.PathLike | None = None,
        readonly: bool = False,
    ):
        self.path = Path(path)
        self.warning = ''
        self.imported = 0
        self.damaged: dict[int, str] = {}  # row id -> why it cannot be read
        self._remeasured: dict[int, np.ndarray] = {}  # row id -> its features measured again
        self._prefix_memo: dict[int, np.ndarray] = {}  # row id -> prefixes (store_prefixes)
        self._reported: set[int] = set()
        self._lock = threading.Lock()
        self._lock_fd = None
        foreign = not_a_store(self.path)
        if foreign:
            raise StoreError(f'{self.path}: {foreign}; give corrections_path a store or a new file')
        if readonly:  # a reader beside a running classifier (WAL: readers never block it)
            if not self.path.is_file():
                raise StoreError(f'{self.path}: no such corrections store')
            try:
                self._db = sqlite3.connect(
                    f'file:{self.path}?mode=ro', uri=True, check_same_thread=False
                )
                check_tables(self._db)
                self._db.execute('SELECT id, features, samples FROM corrections LIMIT 1')
                self._columns()
            except StoreError as e:
                raise StoreError(f'{self.path}: {e}') from None
            except sqlite3.DatabaseError as e:
                raise StoreError(f'{self.path}: not a readable corrections store ({e})') from None
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._lock_fd = os.open(str(self.path) + '.lock', os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as e:
            raise StoreError(f'{self.path}: cannot open the corrections store ({e})') from None
        try:
            fcntl.flock(self._lock_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self._lock_fd)
            raise StoreBusyError(
                f'{self.path}: the corrections store is in use by another classifier; '
                'give this one its own corrections_path'
            ) from None
        try:
            self._db = self._open()
        except StoreError as e:  # something else's database: left as it is
            os.close(self._lock_fd)
            with contextlib.suppress(OSError):
                os.remove(str(self.path) + '.lock')  # ours, and only just made
            raise StoreError(
                f'{self.path}: {e}; give corrections_path a store or a new file'
            ) from None
        except sqlite3.DatabaseError as e:
            aside = move_aside(self.path)
            self.warning = f'{self.path} could not be read ({e}); kept aside as {aside}'
            self._db = self._open()
        legacy = Path(legacy_h5) if legacy_h5 else self.path.with_name('corrections.h5')
        if legacy.exists():
            from .store_io import import_legacy

            import_legacy(self, legacy)

    # -- opening ----------------------------------------------------------------------
    def _open(self) -> sqlite3.Connection:
        db = sqlite3.connect(str(self.path), check_same_thread=False, isolation_level=None)
        try:
            check_tables(db)  # before anything is written to someone else's database
            db.execute('PRAGMA journal_mode=WAL')
            db.execute('PRAGMA synchronous=FULL')  # fsync the log at every commit
            ok = db.execute('PRAGMA quick_check').fetchone()[0]
            if ok != 'ok':
                raise sqlite3.DatabaseError(f'integrity check: {ok}')
            db.executescript(SCHEMA)
            version = db.execute("SELECT value FROM meta WHERE key='schema'").fetchone()
            if version is None:
                db.execute("INSERT INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
            elif int(version[0]) != SCHEMA_VERSION:
                migrate(db, int(version[0]))  # StoreError for a newer one: left as it is
            db.execute('SELECT id, features, samples FROM corrections LIMIT 1').fetchall()
        except (sqlite3.DatabaseError, ValueError, StoreError):
            db.close()
            raise
        return db

    def _columns(self) -> str:
        """The select list of the schema 2 columns: theirs, or their defaults in a store of
        schema 1 opened read-only (which cannot be migrated)."""
        names = {r[1] for r in self._db.execute('PRAGMA table_info(corrections)')}
        return 'teacher, withdrawn' if 'teacher' in names else _SCHEMA_1_COLUMNS

    # -- writing ----------------------------------------------------------------------
    def add(
        self,
        window: Samples,
        features: np.ndarray,
        skill: str,
        *,
        window_id: int,
        stamp_ns: int = 0,
        predicted: str = '',
        model_version: int = 0,
        meta: dict[str, str] | None = None,
        teacher: str = '',
        prefixes: np.ndarray | None = None,
    ) -> int:
        """Append one correction and make it durable (committed and fsynced) before
        returning its row id. `meta` entries are written in the same transaction;
        `prefixes`, the window's prefix features (prefix.prefix_rows), beside it (None:
        cut when a retraining first needs them, store_prefixes.py).
        Raises OSError / sqlite3.Error when the disk refuses; nothing is half-written."""
        skill = skill_id(skill)
        row = (
            int(window_id),
            int(round(float(window.t[0]) * 1e9)),
            int(stamp_ns),
            skill,
            predicted,
            int(skill == predicted),
            int(model_version),
            time.time(),
            pack(np.asarray(features, dtype=np.float64)),
            pack(window_to_array(window)),
            str(teacher),
            0,
            None if prefixes is None else pack(np.asarray(prefixes, dtype=np.float64)),
        )
        return self._append(row, meta)

    def withdraw(self, window_id: int, *, stamp_ns: int = 0, teacher: str = '') -> int | None:
        """Append a withdrawal of the latest verdict on `window_id`, durably, and return its
        row id; None (nothing written) when the window has no verdict to take back."""
        with self._lock:
            last = self._db.execute(
                'SELECT window_start_ns, skill, withdrawn FROM corrections WHERE window_id=? '
                'ORDER BY id DESC LIMIT 1',
                (int(window_id),),
            ).fetchone()
        if last is None or last[2]:
            return None
        row = (
            int(window_id),
            int(last[0]),
            int(stamp_ns),
            str(last[1]),
            '',
            0,
            0,
            time.time(),
            b'',
            b'',
            str(teacher),
            1,
            None,
        )
        return self._append(row, None)

    def _append(self, row: tuple, meta: dict[str, str] | None) -> int:
        with self._lock:
            try:
                self._db.execute('BEGIN IMMEDIATE')
                cur = self._db.execute(INSERT, row)
                for k, v in (meta or {}).items():
                    self._db.execute('INSERT OR REPLACE INTO meta VALUES (?, ?)', (k, str(v)))
                self._db.execute('COMMIT')
            except BaseException:
                if self._db.in_transaction:
                    self._db.execute('ROLLBACK')
                raise
            assert cur.lastrowid is not None  # set by the INSERT
            return int(cur.lastrowid)

    def remember_window(
        self,
        window_id: int,
        window: Samples,
        features: np.ndarray,
        skill: str,
        model_version: int,
        keep: int,
    ) -> None:
        """Keep a labelled window (and only the last `keep`), so it can still be corrected
        after a restart. Committed without the fsync of a correction (WAL with
        synchronous=NORMAL survives a killed process, not a power cut): a window is not
        yet something the teacher gave."""
        row = (
            int(window_id),
            skill,
            int(model_version),
            pack(np.asarray(features, dtype=np.float64)),
            pack(window_to_array(window)),
        )
        with self._lock:
            keep_window(self._db, row, keep)

    def remembered_windows(self, last: int) -> list[tuple[int, Samples, np.ndarray, str, int]]:
        """The last `last` windows kept by remember_window, oldest first:
        (window_id, window, features, skill, model_version)."""
        with self._lock:
            return kept_windows(self._db, last)

    def set_meta(self, key: str, value) -> None:
        with self._lock:
            self._db.execute('INSERT OR REPLACE INTO meta VALUES (?, ?)', (key, str(value)))

    def meta(self, key: str) -> str | None:
        with self._lock:
            row = self._db.execute('SELECT value FROM meta WHERE key=?', (key,)).fetchone()
        return None if row is None else row[0]

    # -- reading ----------------------------------------------------------------------
    def __len__(self) -> int:
        """How many rows the store holds (every verdict and withdrawal)."""
        with self._lock:
            return int(self._db.execute('SELECT COUNT(*) FROM corrections').fetchone()[0])

    def n_counted(self) -> int:
        """How many corrections training uses (the latest verdict per window, none
        withdrawn or rolled back), damaged ones included."""
        with self._lock:
            sql = f'SELECT COUNT(*) FROM ({self._counted_sql(None)})'
            return int(self._db.execute(sql).fetchone()[0])

    def last_id(self) -> int:
        with self._lock:
            return int(
                self._db.execute('SELECT COALESCE(MAX(id), 0) FROM corrections').fetchone()[0]
            )

    def training_set(self, up_to_id: int | None = None) -> tuple[np.ndarray, list[str]]:
        """(features (n, 33), skills) to retrain on: the latest verdict on each window (a
        window corrected twice counts once, as the teacher last said), rows <= up_to_id,
        leaving out a window whose latest row is a withdrawal and the rows a rollback
        excluded (`excluded`). A damaged latest verdict is left out (never replaced by the
        verdict it overrode) and recorded in `damaged`."""
        with self._lock:
            rows = self._db.execute(
                'SELECT id, features, skill FROM corrections WHERE id IN ('
                f'{self._counted_sql(up_to_id)}) ORDER BY id'
            ).fetchall()
        Z, skills = [], []
        for row_id, f, skill in rows:
            try:
                z, sk = self._features(row_id, f), skill_of(skill)
            except DamagedRow as e:
                self._damaged(row_id, e)
                continue
            Z.append(z)
            skills.append(sk)
        return (np.array(Z) if Z else np.empty((0, N_FEATURES))), skills

    def _features(self, row_id: int, blob, samples=None) -> np.ndarray:
        """A row's features (store_rows.features_of: an earlier definition's measured again)."""
        return features_of(
            blob, samples or partial(self._samples, row_id), self._remeasured, row_id
        )

    def _samples(self, row_id: int):
        with self._lock:
            got = self._db.execute(
                'SELECT samples FROM corrections WHERE id=?', (row_id,)
            ).fetchone()
        return got[0] if got else None

    def corrections(
        self, with_windows: bool = True, counted: bool = False
    ) -> Iterator[StoredCorrection]:
        """Every readable verdict in the order stored (withdrawals are not verdicts), or with
        `counted` only those training uses (training_set); damaged rows are skipped and
        recorded in `damaged`."""
        cols = 'id, window_id, stamp_ns, skill, predicted, confirmed, model_version, received'
        with self._lock:
            extra = self._columns()
            which = (
                f'id IN ({self._counted_sql(None)})'
                if counted
                else ('NOT withdrawn' if extra != _SCHEMA_1_COLUMNS else '1')
            )
            rows = self._db.execute(
                f'SELECT {cols}, features, {"samples" if with_windows else "NULL"}, {extra} '
                f'FROM corrections WHERE {which} ORDER BY id'
            ).fetchall()
        for r in rows:
            try:
                c = StoredCorrection(
                    int(r[0]),
                    int(r[1]),
                    int(r[2]),
                    skill_of(r[3]),
                    str(r[4]),
                    bool(r[5]),
                    int(r[6]),
                    float(r[7]),
                    self._features(r[0], r[8], r[9] if with_windows else None),
                    window_of(r[9]) if with_windows else None,
                    str(r[10]),
                )
            except (DamagedRow, TypeError, ValueError) as e:
                self._damaged(r[0], e)
                continue
            yield c

    # -- versions and rollbacks (core/recognition/store_versions.py) -------------------
    def _counted_sql(self, up_to_id: int | None) -> str:
        withdrawals = self._columns() != _SCHEMA_1_COLUMNS
        return store_versions.counted_sql(self._db, up_to_id, withdrawals)

    def excluded(self) -> list[tuple[int, int]]:
        """The row-id ranges (lo, hi] that rollbacks left out."""
        with self._lock:
            return store_versions.excluded(self._db)

    def record_version(self, version: int, up_to_id: int) -> None:
        """Note what a new model version was trained on (rows up to `up_to_id`, less the
        ranges excluded now) and keep it as the versions' high-water mark, durably and
        before anyone sees the version."""
        with self._lock:
            store_versions.record_version(self._db, version, up_to_id)

    def versions(self) -> list[int]:
        """The model versions retrainings made on this store, oldest first."""
        with self._lock:
            return store_versions.versions(self._db)

    def roll_back_to(self, version: int) -> int:
        """Make the training set that of `version` again (0: no correction at all), durably;
        rows are kept, never deleted. Returns the last row id the rollback covers. KeyError
        for a version this store never made."""
        with self._lock:
            return store_versions.roll_back_to(self._db, version)

    def _damaged(self, row_id, e: Exception) -> None:
        self.damaged[int(row_id)] = str(e) if isinstance(e, DamagedRow) else f'unreadable ({e})'

    def new_damaged(self) -> dict[int, str]:
        """The damaged rows found since the last call (each reported once)."""
        new = {k: v for k, v in self.damaged.items() if k not in self._reported}
        self._reported.update(new)
        return new

    def export(self, path: str | os.PathLike) -> int:
        """Write the corrections training uses (the latest verdict per window, none withdrawn
        or rolled back) as a KROCO-layout dataset (50 Hz rows, through the one resampler),
        atomically. Returns the number of entries."""
        from .store_io import export_corrections

        return export_corrections(self.corrections(counted=True), path)

    def close(self) -> None:
        with self._lock:
            self._db.close()  # a second close is allowed; a closed store's calls then raise
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the flock
            self._lock_fd = None
