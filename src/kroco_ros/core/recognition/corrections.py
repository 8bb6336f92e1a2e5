"""The teacher's corrections: an append-only store, durable before the receipt is sent.

One SQLite database (the standard library's sqlite3) in WAL mode with synchronous=FULL:
adding a correction appends one row and fsyncs the log, so it costs the same with 10 or
10,000 stored, and a kill at any moment leaves every committed row readable (SQLite's
own recovery replays or drops the log tail). Each row keeps the window as it was
labelled (its samples at their own rate, so nothing the teacher judged is lost and an
export can resample it) and its Table I features as labelled (so retraining does not
featurise every stored window again, and retrains on exactly the vector the teacher saw
labelled).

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
import json
import os
import sqlite3
import threading
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..samples import KROCO_RATE_HZ, Samples, resample
from ..skills import skill_id
from .features import N_FEATURES
from .store_rows import (
    INSERT,
    SCHEMA,
    SCHEMA_VERSION,
    DamagedRow,
    StoreBusyError,
    StoreError,
    check_tables,
    features_of,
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
    features: np.ndarray  # (30,) as labelled
    window: Samples | None  # None when only features were asked for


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
            self._import_legacy(legacy)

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
                raise sqlite3.DatabaseError(f'schema version {version[0]}, not {SCHEMA_VERSION}')
            db.execute('SELECT id, features, samples FROM corrections LIMIT 1').fetchall()
        except (sqlite3.DatabaseError, ValueError, StoreError):
            db.close()
            raise
        return db

    def _import_legacy(self, legacy: Path) -> None:
        from .dataset import DatasetError, read_dataset
        from .features import extract

        st = legacy.stat()
        key = f'imported:{legacy.name}:{st.st_size}:{int(st.st_mtime)}'
        if self.meta(key) is not None:
            return
        try:
            items = read_dataset(legacy).interactions
        except DatasetError as e:
            self.warning = (self.warning + '; ' if self.warning else '') + (
                f'{legacy} (earlier format) could not be read, not imported: {e}'
            )
            return
        rows = []
        for it in items:
            w = it.samples
            try:
                z = extract(w)
            except ValueError:
                continue
            a = it.attrs
            rows.append(
                (
                    int(a.get('window_id', 0)),
                    int(round(float(w.t[0]) * 1e9)),
                    0,
                    it.skill,
                    str(a.get('predicted', '')),
                    int(str(a.get('predicted', '')) == it.skill),
                    int(a.get('model_version', 0)),
                    st.st_mtime,
                    pack(z),
                    pack(window_to_array(w)),
                )
            )
        with self._lock:
            self._db.execute('BEGIN IMMEDIATE')
            self._db.executemany(INSERT, rows)
            self._db.execute('INSERT OR REPLACE INTO meta VALUES (?, ?)', (key, str(len(rows))))
            self._db.execute('COMMIT')
        self.imported = len(rows)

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
    ) -> int:
        """Append one correction and make it durable (committed and fsynced) before
        returning its row id. `meta` entries are written in the same transaction.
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
        )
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
            self._db.execute('PRAGMA synchronous=NORMAL')
            try:
                self._db.execute('BEGIN IMMEDIATE')
                self._db.execute(
                    'INSERT OR REPLACE INTO windows (window_id, skill, model_version, features, samples) '
                    'VALUES (?,?,?,?,?)',
                    row,
                )
                self._db.execute(
                    'DELETE FROM windows WHERE seq NOT IN '
                    '(SELECT seq FROM windows ORDER BY seq DESC LIMIT ?)',
                    (int(keep),),
                )
                self._db.execute('COMMIT')
            except BaseException:
                if self._db.in_transaction:
                    self._db.execute('ROLLBACK')
                raise
            finally:
                self._db.execute('PRAGMA synchronous=FULL')

    def remembered_windows(self, last: int) -> list[tuple[int, Samples, np.ndarray, str, int]]:
        """The last `last` windows kept by remember_window, oldest first:
        (window_id, window, features, skill, model_version)."""
        with self._lock:
            rows = self._db.execute(
                'SELECT window_id, samples, features, skill, model_version FROM windows '
                'ORDER BY seq DESC LIMIT ?',
                (int(last),),
            ).fetchall()
        out = []
        for r in reversed(rows):
            try:  # a kept window that cannot be read is only no longer correctable
                out.append(
                    (int(r[0]), window_of(r[1]), features_of(r[2]), skill_of(r[3]), int(r[4]))
                )
            except (DamagedRow, TypeError, ValueError):
                continue
        return out

    def set_meta(self, key: str, value) -> None:
        with self._lock:
            self._db.execute('INSERT OR REPLACE INTO meta VALUES (?, ?)', (key, str(value)))

    def meta(self, key: str) -> str | None:
        with self._lock:
            row = self._db.execute('SELECT value FROM meta WHERE key=?', (key,)).fetchone()
        return None if row is None else row[0]

    # -- reading ----------------------------------------------------------------------
    def __len__(self) -> int:
        with self._lock:
            return int(self._db.execute('SELECT COUNT(*) FROM corrections').fetchone()[0])

    def last_id(self) -> int:
        with self._lock:
            return int(
                self._db.execute('SELECT COALESCE(MAX(id), 0) FROM corrections').fetchone()[0]
            )

    def training_set(self, up_to_id: int | None = None) -> tuple[np.ndarray, list[str]]:
        """(features (n, 30), skills) to retrain on: the latest verdict on each window (a
        window corrected twice counts once, as the teacher last said), rows <= up_to_id.
        A damaged latest verdict is left out (never replaced by the verdict it overrode)
        and recorded in `damaged`."""
        limit = up_to_id if up_to_id is not None else 2**62
        with self._lock:
            rows = self._db.execute(
                'SELECT id, features, skill FROM corrections WHERE id IN ('
                ' SELECT MAX(id) FROM corrections WHERE id <= ?'
                ' GROUP BY window_id, window_start_ns) ORDER BY id',
                (limit,),
            ).fetchall()
        Z, skills = [], []
        for row_id, f, skill in rows:
            try:
                z, sk = features_of(f), skill_of(skill)
            except DamagedRow as e:
                self._damaged(row_id, e)
                continue
            Z.append(z)
            skills.append(sk)
        return (np.array(Z) if Z else np.empty((0, N_FEATURES))), skills

    def corrections(self, with_windows: bool = True) -> Iterator[StoredCorrection]:
        """Every readable correction in the order stored; damaged rows are skipped and
        recorded in `damaged`."""
        cols = 'id, window_id, stamp_ns, skill, predicted, confirmed, model_version, received'
        with self._lock:
            rows = self._db.execute(
                f'SELECT {cols}, features, {"samples" if with_windows else "NULL"} '
                'FROM corrections ORDER BY id'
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
                    features_of(r[8]),
                    window_of(r[9]) if with_windows else None,
                )
            except (DamagedRow, TypeError, ValueError) as e:
                self._damaged(r[0], e)
                continue
            yield c

    def _damaged(self, row_id, e: Exception) -> None:
        self.damaged[int(row_id)] = str(e) if isinstance(e, DamagedRow) else f'unreadable ({e})'

    def new_damaged(self) -> dict[int, str]:
        """The damaged rows found since the last call (each reported once)."""
        new = {k: v for k, v in self.damaged.items() if k not in self._reported}
        self._reported.update(new)
        return new

    def export(self, path: str | os.PathLike) -> int:
        """Write every correction as a KROCO-layout dataset (50 Hz rows, through the one
        resampler), atomically. Returns the number of entries."""
        from .dataset import Interaction, write_dataset

        items: list[Interaction] = []
        for c in self.corrections():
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
                    },
                )
            )
        write_dataset(path, items, attrs={'kind': 'kroco_ros corrections'})
        return len(items)

    def close(self) -> None:
        with self._lock:
            self._db.close()  # a second close is allowed; a closed store's calls then raise
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the flock
            self._lock_fd = None
