"""Early recognition retrained on the teacher's corrections (issue 22 item 3): a stored
correction's window is cut into the training prefixes once, when it is stored; a
retraining stacks those rows without reading a window back, and the provisional labels
follow the correction; a withdrawn correction drops out; a store of schema 2 is migrated
and its rows are cut once, when a retraining first needs them."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from kroco_ros.core.recognition.classifier import SkillClassifier
from kroco_ros.core.recognition.corrections import CorrectionStore
from kroco_ros.core.recognition.features import N_FEATURES, extract
from kroco_ros.core.recognition.prefix import prefix_rows, prefixes
from kroco_ros.core.recognition.store_prefixes import prefix_set
from kroco_ros.core.recognition.store_rows import SCHEMA_VERSION, pack
from support.windows import T0, press_slide_model, receipts, synthetic_window


def _skills_so_far(model, windows) -> list[str]:
    return [model.label_prefix(p)[0].skill for w in windows for p in prefixes(w)]


def _no_window_read(store):
    def refuse(row_id):
        raise AssertionError(f'row {row_id}: a retraining read a window back')

    store._samples = refuse


def test_provisional_labels_follow_corrections_cut_once_when_stored(tmp_path):
    rng = np.random.default_rng(7)
    model = press_slide_model(rng, 10, prefixes=True)
    model.prefix_model()
    store = CorrectionStore(tmp_path / 'corrections.sqlite')
    c = SkillClassifier(model, store, warn=lambda k, t: None)
    slides = [synthetic_window('press_and_slide', rng, T0 + 10 * i, dur=1.6) for i in range(6)]
    fresh = [synthetic_window('press_and_slide', rng, T0 + 100 + 10 * i, dur=1.6) for i in range(3)]
    before = _skills_so_far(model, slides + fresh)
    assert before.count('press_and_slide') > 0.8 * len(before)  # read as what they look like
    for i, w in enumerate(slides):
        c.label(w, i + 1)
    _no_window_read(store)  # from here on, nothing may read a window back
    got = receipts(c, [(i + 1, 'press', i + 1) for i in range(6)])  # the teacher: presses
    assert all(r.stored for r in got) and c.wait_idle(60)
    kept = store._db.execute('SELECT prefixes FROM corrections ORDER BY id').fetchall()
    assert all(b is not None for (b,) in kept)  # cut when stored
    n = sum(len(prefix_rows(w)) for w in slides)
    new = c.model
    assert new.model_version > model.model_version and new.prefixes_.fitted is not None
    assert new.prefixes_.skills == model.prefixes_.skills + ['press'] * n
    assert new.prefixes_.standby is None  # the one before let go once fitted
    after = _skills_so_far(new, slides + fresh)
    assert after.count('press') > 0.8 * len(after)
    corrected_fresh = _skills_so_far(new, fresh)
    assert corrected_fresh.count('press') > _skills_so_far(model, fresh).count('press')
    # Withdrawn, the corrections leave the prefix model too: the file's is used again.
    for i in range(6):
        assert c.correct(i + 1, '', 100 + i, withdraw=True).stored
    assert c.wait_idle(60) and c.model.prefixes_ is model.prefixes_
    assert _skills_so_far(c.model, fresh) == _skills_so_far(model, fresh)
    c.close()
    store.close()


def test_the_prefix_model_before_labels_until_the_retrained_one_is_fitted():
    rng = np.random.default_rng(8)
    model = press_slide_model(rng, 6, prefixes=True)
    old = model.prefix_model()
    w = synthetic_window('press', rng)
    new = model.retrained(extract(w)[None, :], ['press'], (prefix_rows(w), ['press'] * 6), old)
    assert new.prefixes_.fitted is None and new.prefix_labeller() is old
    assert new.label_prefix(w)[0].skill == old.label(w).skill
    fitted = new.prefix_model()
    assert fitted is not old and new.prefix_labeller() is fitted
    assert model.prefixes_.fitted is old  # the file's prefixes are not changed
    # At start the file's prefix model may still be being fitted: it labels once it is.
    fresh = press_slide_model(np.random.default_rng(8), 6, prefixes=True)
    early = fresh.retrained(extract(w)[None, :], ['press'], (prefix_rows(w), ['press'] * 6))
    early.prefixes_.standby = fresh.prefixes_  # as the classifier gives it
    assert early.prefix_labeller() is None and early.label_prefix(w) is None
    fitted = fresh.prefix_model()
    assert early.prefix_labeller() is fitted and early.prefixes_.fitted is None


def _schema_2_store(path, windows):
    """A store as schema 2 left it: no prefixes column."""
    store = CorrectionStore(path)
    for i, w in enumerate(windows):
        store.add(w, extract(w), 'press', window_id=i + 1, stamp_ns=i + 1, predicted='touch')
    store.close()
    db = sqlite3.connect(path)
    db.execute('ALTER TABLE corrections DROP COLUMN prefixes')
    db.execute("UPDATE meta SET value='2' WHERE key='schema'")
    db.commit()
    db.close()


def test_a_schema_2_store_is_migrated_and_its_rows_cut_once_when_needed(tmp_path):
    rng = np.random.default_rng(9)
    windows = [synthetic_window('press_and_slide', rng, T0 + 10 * i) for i in range(3)]
    path = tmp_path / 'c.sqlite'
    _schema_2_store(path, windows)
    store = CorrectionStore(path)
    assert not store.warning and store.meta('schema') == str(SCHEMA_VERSION) == '3'
    assert len(store.training_set()[1]) == 3  # nothing lost
    # A row of another feature definition (another width) is cut again too.
    store._db.execute('UPDATE corrections SET prefixes=? WHERE id=3', (pack(np.ones((2, 5))),))
    P, skills = prefix_set(store)
    want = np.vstack([prefix_rows(w) for w in windows])
    assert P.shape == (len(want), N_FEATURES) and np.allclose(P, want)
    assert skills == ['press'] * len(want)
    _no_window_read(store)  # written back: the next retraining reads only the rows
    P2, _ = prefix_set(store)
    assert np.array_equal(P, P2)
    store.close()
    reopened = CorrectionStore(path)
    assert np.array_equal(prefix_set(reopened)[0], P)
    reopened.close()


def test_a_store_of_schema_4_is_still_refused(tmp_path):
    from kroco_ros.core.recognition.store_rows import StoreError

    path = tmp_path / 'c.sqlite'
    CorrectionStore(path).close()
    db = sqlite3.connect(path)
    db.execute("UPDATE meta SET value='4' WHERE key='schema'")
    db.commit()
    db.close()
    with pytest.raises(StoreError, match='schema version 4, made by a newer kroco_ros'):
        CorrectionStore(path)
