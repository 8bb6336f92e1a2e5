"""A correction's whole life in the classifier's core (issue 20 item 1, issue 19 item 3):
its receipts say when it is stored and which model version really contains it, a failed
retraining says so in the receipts and the counts, a verdict can be withdrawn and the
model rolled back to an earlier version, a correction says which teacher gave it, and a
store of the earlier schema is migrated in place with nothing lost."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from kroco_ros.core.recognition.classifier import SkillClassifier
from kroco_ros.core.recognition.corrections import CorrectionStore, StoreError
from kroco_ros.core.recognition.features import extract
from kroco_ros.core.recognition.model import SkillModel
from kroco_ros.core.recognition.receipt import IN_MODEL, REFUSED, RETRAIN_FAILED, STORED
from kroco_ros.core.recognition.store_rows import SCHEMA_VERSION
from support.windows import press_slide_model, synthetic_window


@pytest.fixture(scope='module')
def base_model():
    return press_slide_model(np.random.default_rng(0), 10, trained_on='test')


def _classifier(base_model, path, model_cls=SkillModel):
    store = CorrectionStore(path)
    m = model_cls(C=100, trained_on='test').fit(
        base_model.training_features_, base_model.training_skills_
    )
    return SkillClassifier(m, store), store


def _submit(c, wid, skill, stamp, every, **kw):
    c.submit(wid, skill, stamp, every.append, **kw)
    assert c.wait_idle(60)


def test_a_withdrawn_verdict_leaves_the_model_and_a_rollback_returns_to_a_version(
    base_model, tmp_path
):
    rng = np.random.default_rng(3)
    c, store = _classifier(base_model, tmp_path / 'c.sqlite')
    windows = {wid: synthetic_window('press', rng) for wid in (1, 2, 3)}
    for wid, w in windows.items():
        c.label(w, wid)
    every: list = []
    _submit(c, 1, 'press_and_slide', 10, every, teacher='ana')
    v1 = c.model.model_version
    assert c.model.n_training_windows_ == 21 and v1 == 2
    _submit(c, 2, 'press_and_slide', 20, every)
    assert c.model.n_training_windows_ == 22

    # The teacher takes back window 1's verdict: receipted like a correction, and the next
    # model no longer holds it; withdrawing it again is refused (nothing left to take back).
    _submit(c, 1, '', 30, every, withdraw=True, teacher='ana')
    assert c.model.n_training_windows_ == 21
    w30 = [r for r in every if r.stamp_ns == 30]
    assert [(r.status, r.withdraw, r.teacher) for r in w30] == [
        (STORED, True, 'ana'),
        (IN_MODEL, True, 'ana'),
    ]
    assert w30[1].model_version == c.model.model_version
    _submit(c, 1, '', 31, every, withdraw=True)
    (again,) = [r for r in every if r.stamp_ns == 31]
    assert again.status == REFUSED and 'no stored verdict' in again.reason

    # A rollback to the first version made: window 2's verdict is left out again, under a
    # new version number, and nothing is deleted from the store.
    rows = len(store)
    ok, why, v = c.rollback(v1)
    assert ok and why == '' and v == max(store.versions()) and v > v1
    Z, skills = store.training_set()
    assert len(skills) == 1 and np.array_equal(Z[0], extract(windows[1]))
    assert c.model.n_training_windows_ == 21 and len(store) == rows
    # Back to the model file itself, and a version that never was: refused with the reason.
    assert c.rollback(0)[:2] == (True, '') and c.model.n_training_windows_ == 20
    ok, why, _ = c.rollback(999)
    assert not ok and 'no model version 999' in why
    # Corrections after a rollback count as usual.
    _submit(c, 3, 'press_and_slide', 40, every)
    assert c.model.n_training_windows_ == 21
    c.close()
    store.close()
    # The versions and the exclusions survive a restart.
    c, store = _classifier(base_model, tmp_path / 'c.sqlite')
    assert c.wait_idle(60) and c.model.n_training_windows_ == 21
    assert [s.stamp_ns for s in store.corrections(with_windows=False, counted=True)] == [40]
    assert {s.teacher for s in store.corrections(with_windows=False)} == {'ana', ''}
    c.close()
    store.close()


class _Failing(SkillModel):
    """A model whose retrainings fail, as one with an unusable training set does."""

    def retrained(self, *a, **kw):
        raise ValueError('the training set is unusable')


def test_a_failed_retraining_is_told_in_the_receipts_and_the_counts(base_model, tmp_path):
    rng = np.random.default_rng(4)
    c, store = _classifier(base_model, tmp_path / 'c.sqlite', _Failing)
    for wid in (1, 2):
        c.label(synthetic_window('press', rng), wid)
    every: list = []
    _submit(c, 1, 'press_and_slide', 1, every)
    _submit(c, 2, 'press_and_slide', 2, every)
    by = {}
    for r in every:
        by.setdefault(r.stamp_ns, []).append(r.status)
    # Each is told once: stored, then that the retraining meant to contain it failed.
    assert by == {1: [STORED, RETRAIN_FAILED], 2: [STORED, RETRAIN_FAILED]}
    failed = [r for r in every if r.status == RETRAIN_FAILED]
    assert all('unusable' in r.reason and r.model_version == 0 and r.stored for r in failed)
    assert c.retrain_failures == 2 and 'unusable' in c.last_retrain_error
    assert c.model.model_version == 1 and len(store) == 2  # the model stays, the rows too
    c.close()
    store.close()


def test_a_teacher_name_is_bounded_and_kept(base_model, tmp_path):
    rng = np.random.default_rng(5)
    c, store = _classifier(base_model, tmp_path / 'c.sqlite')
    c.label(synthetic_window('press', rng), 1)
    r = c.correct(1, 'press', 1, teacher='x' * 65)
    assert r.status == REFUSED and '65 characters' in r.reason and len(r.teacher) < 65
    r = c.correct(1, 'press', 2, teacher='bo')
    assert r.status == STORED and r.teacher == 'bo'
    c.close()
    store.close()


def _schema_1_store(path, n=3):
    """A store as kroco_ros 0.1 wrote it: no teacher or withdrawn column, no versions."""
    rng = np.random.default_rng(6)
    store = CorrectionStore(path)
    for i in range(1, n + 1):
        w = synthetic_window('press', rng)
        store.add(w, extract(w), 'press_and_slide', window_id=i, stamp_ns=i, predicted='press')
    store.close()
    db = sqlite3.connect(path)
    db.execute('DROP TABLE versions')
    db.execute(
        'CREATE TABLE old (id INTEGER PRIMARY KEY AUTOINCREMENT, window_id INTEGER NOT NULL, '
        'window_start_ns INTEGER NOT NULL, stamp_ns INTEGER NOT NULL, skill TEXT NOT NULL, '
        'predicted TEXT NOT NULL, confirmed INTEGER NOT NULL, model_version INTEGER NOT NULL, '
        'received REAL NOT NULL, features BLOB NOT NULL, samples BLOB NOT NULL)'
    )
    db.execute(
        'INSERT INTO old SELECT id, window_id, window_start_ns, stamp_ns, skill, predicted, '
        'confirmed, model_version, received, features, samples FROM corrections'
    )
    db.execute('DROP TABLE corrections')
    db.execute('ALTER TABLE old RENAME TO corrections')
    db.execute("UPDATE meta SET value='1' WHERE key='schema'")
    db.commit()
    db.close()


def test_a_store_of_the_earlier_schema_is_read_and_migrated_in_place(tmp_path):
    path = tmp_path / 'c.sqlite'
    _schema_1_store(path)
    reader = CorrectionStore(path, readonly=True)  # beside a running classifier: as it is
    assert [c.stamp_ns for c in reader.corrections(with_windows=False)] == [1, 2, 3]
    assert len(reader.training_set()[1]) == 3
    reader.close()
    store = CorrectionStore(path)
    assert not store.warning and store.meta('schema') == str(SCHEMA_VERSION)
    assert [c.stamp_ns for c in store.corrections(with_windows=False)] == [1, 2, 3]
    assert store.withdraw(2) is not None and len(store.training_set()[1]) == 2
    store.close()


def test_a_store_of_a_newer_schema_is_refused_and_left_as_it_is(tmp_path):
    path = tmp_path / 'c.sqlite'
    CorrectionStore(path).close()
    db = sqlite3.connect(path)
    db.execute("UPDATE meta SET value='99' WHERE key='schema'")
    db.commit()
    db.close()
    before = path.read_bytes()
    with pytest.raises(StoreError, match='newer kroco_ros'):
        CorrectionStore(path)
    assert path.read_bytes() == before and not list(tmp_path.glob('*unreadable*'))
