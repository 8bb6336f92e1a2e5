"""What the teacher gave stays usable when part of the store is damaged (issue 20, items
1 and 4): a row that cannot be read is kept as it is, reported once by id with its
reason and left out of training and export, while everything else goes on; and the
store's path opens only a store or nothing, never moving what the user keeps there."""

from __future__ import annotations

import io
import sqlite3

import numpy as np
import pytest

from kroco_ros.core.recognition.classifier import SkillClassifier
from kroco_ros.core.recognition.corrections import CorrectionStore, StoreError
from kroco_ros.core.recognition.dataset import read_dataset
from kroco_ros.core.recognition.features import N_FEATURES, extract
from kroco_ros.core.recognition.model import SkillModel
from support.cli import run_kroco
from support.windows import press_slide_model, receipts, synthetic_window


def _npy(a) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return buf.getvalue()


# One damage per row: (column, value, the reason's words).
DAMAGE = {
    2: ('features', b'overwritten', 'features: not an array'),
    3: ('skill', 'juggle', "skill 'juggle': not a skill"),
    4: ('features', _npy(np.zeros(3)), 'features: shape (3,), not (33,)'),
    5: ('features', _npy(np.full(N_FEATURES, np.nan)), 'features: values that are not finite'),
    6: ('samples', _npy(np.zeros((5, 3), np.float32)), 'window: float32 values'),
}


def _store_with_damage(path, n=7):
    rng = np.random.default_rng(5)
    store = CorrectionStore(path)
    for i in range(1, n + 1):
        w = synthetic_window('press' if i % 2 else 'press_and_slide', rng)
        store.add(w, extract(w), 'press', window_id=i, predicted='press_and_slide')
    store.close()
    db = sqlite3.connect(path)
    for row, (col, value, _) in DAMAGE.items():
        db.execute(f'UPDATE corrections SET {col}=? WHERE id=?', (value, row))
    db.commit()
    raw = db.execute('SELECT * FROM corrections ORDER BY id').fetchall()
    db.close()
    return raw


def test_damaged_rows_are_kept_reported_once_and_left_out(tmp_path):
    path = tmp_path / 'c.sqlite'
    raw = _store_with_damage(path)
    store = CorrectionStore(path)
    Z, skills = store.training_set()
    # Rows 1 and 7 are whole; row 6 only lost its window, which training does not need.
    assert Z.shape == (3, N_FEATURES) and skills == ['press'] * 3
    assert set(store.damaged) == {2, 3, 4, 5}
    for row in (2, 3, 4, 5):
        assert DAMAGE[row][2] in store.damaged[row]
    assert set(store.new_damaged()) == {2, 3, 4, 5} and store.new_damaged() == {}
    assert [c.id for c in store.corrections()] == [1, 7]
    assert DAMAGE[6][2] in store.damaged[6] and set(store.new_damaged()) == {6}
    assert store.export(tmp_path / 'out.h5') == 2
    assert len(read_dataset(tmp_path / 'out.h5').interactions) == 2
    assert len(store) == 7  # nothing erased...
    store.close()
    db = sqlite3.connect(path)
    assert db.execute('SELECT * FROM corrections ORDER BY id').fetchall() == raw  # ...or rewritten
    db.close()


def test_the_classifier_retrains_past_a_damaged_row_and_says_which(tmp_path):
    path = tmp_path / 'c.sqlite'
    _store_with_damage(path)
    base = press_slide_model(np.random.default_rng(0), 6, trained_on='test')
    warnings = []
    store = CorrectionStore(path)
    model = SkillModel(C=100, trained_on='test').fit(base.training_features_, base.training_skills_)
    c = SkillClassifier(model, store, warn=lambda k, t: warnings.append(t))
    try:
        assert c.wait_idle(30)
        v = c.model.model_version  # after the retraining on what was stored at start-up
        rng = np.random.default_rng(9)
        c.label(synthetic_window('press', rng), 100)
        (r,) = receipts(c, [(100, 'press_and_slide', 1)])
        assert r.stored and c.wait_idle(30)
        assert c.model.model_version == v + 1  # retrained past the damaged rows
        assert c.model.extra_metadata['n_corrections'] == 3 + 1
        damaged = [w for w in warnings if 'cannot be read' in w]
        assert len(damaged) == 1 and all(f'row {i}:' in damaged[0] for i in (2, 3, 4, 5))
        c.label(synthetic_window('press', rng), 101)
        (r,) = receipts(c, [(101, 'press', 2)])
        assert c.wait_idle(30) and c.model.model_version == v + 2
        assert len([w for w in warnings if 'cannot be read' in w]) == 1  # reported once
    finally:
        c.close()
        store.close()


def test_corrections_info_and_export_go_on_past_damaged_rows(tmp_path):
    path = tmp_path / 'c.sqlite'
    _store_with_damage(path)
    code, out, err = run_kroco('corrections', 'info', '--store', path)
    assert code == 0 and '2 corrections' in out and 'Traceback' not in out + err
    assert '5 stored corrections cannot be read' in out and 'row 6: window' in out
    code, out, err = run_kroco('corrections', 'export', '--store', path, '-o', tmp_path / 'x.h5')
    assert code == 0 and 'wrote 2 corrections' in out and 'not exported' in out
    assert len(read_dataset(tmp_path / 'x.h5').interactions) == 2


@pytest.mark.parametrize('kind', ['directory', 'model', 'other_sqlite'])
def test_a_path_that_is_not_a_store_is_refused_and_left_as_it_is(tmp_path, kind):
    path = tmp_path / 'c.sqlite'
    if kind == 'directory':
        path.mkdir()
        (path / 'keep.txt').write_text('mine')
    elif kind == 'model':
        path.write_bytes(b'PK\x03\x04' + bytes(range(256)) * 4)  # an .npz is a zip
    else:
        db = sqlite3.connect(path)
        db.execute('CREATE TABLE photos (name TEXT)')
        db.execute("INSERT INTO photos VALUES ('me.jpg')")
        db.commit()
        db.close()
    before = sorted((p.name, p.is_dir() or p.read_bytes()) for p in tmp_path.rglob('*'))
    for readonly in (False, True):
        with pytest.raises(StoreError) as e:
            CorrectionStore(path, readonly=readonly)
        text = str(e.value)
        assert str(path) in text and '\n' not in text and 'not a corrections store' in text
    after = sorted((p.name, p.is_dir() or p.read_bytes()) for p in tmp_path.rglob('*'))
    assert after == before  # nothing moved, renamed, added or written


def test_a_damaged_store_of_ours_is_kept_aside_never_overwritten(tmp_path):
    path = tmp_path / 'c.sqlite'
    for n in range(2):
        rng = np.random.default_rng(n)
        store = CorrectionStore(path)
        w = synthetic_window('press', rng)
        store.add(w, extract(w), 'press', window_id=1)
        store.close()
        data = bytearray(path.read_bytes())
        data[4096 : 4096 + 512] = bytes([0xA5 + n]) * 512  # a page overwritten
        path.write_bytes(bytes(data))
        store = CorrectionStore(path)
        assert 'kept aside' in store.warning and len(store) == 0
        store.close()
        path.unlink()
    asides = sorted(tmp_path.glob('c.sqlite.unreadable-*[!lms]'))
    assert len(asides) == 2  # the second did not overwrite the first
    assert {a.read_bytes()[4096] for a in asides} == {0xA5, 0xA6}


def test_rows_with_table_i_features_only_are_measured_again_from_their_window(tmp_path):
    """A store written before features 30-31 existed holds 30 features per row: training,
    the export's reader and the kept windows measure them again from the stored window
    (what they came from), and the store's rows stay as they were."""
    path = tmp_path / 'c.sqlite'
    rng = np.random.default_rng(8)
    store = CorrectionStore(path)
    wins = [synthetic_window(s, rng) for s in ('press', 'press_and_slide', 'press')]
    for i, w in enumerate(wins, 1):
        store.add(w, extract(w), 'press', window_id=i, predicted='press_and_slide')
        store.remember_window(i, w, extract(w), 'press', 1, keep=10)
    store.close()
    db = sqlite3.connect(path)
    for table, key in (('corrections', 'id'), ('windows', 'window_id')):
        for i, w in enumerate(wins, 1):
            old = _npy(extract(w)[:30])
            db.execute(f'UPDATE {table} SET features=? WHERE {key}=?', (old, i))
    db.commit()
    raw = db.execute('SELECT * FROM corrections ORDER BY id').fetchall()
    db.close()
    store = CorrectionStore(path)
    Z, _ = store.training_set()
    assert Z.shape == (3, N_FEATURES) and store.damaged == {}
    assert np.array_equal(Z, np.array([extract(w) for w in wins]))
    assert [c.features.shape for c in store.corrections()] == [(N_FEATURES,)] * 3
    kept = store.remembered_windows(10)
    assert [k[2].shape for k in kept] == [(N_FEATURES,)] * 3
    store.close()
    db = sqlite3.connect(path)
    assert db.execute('SELECT * FROM corrections ORDER BY id').fetchall() == raw
    db.close()
