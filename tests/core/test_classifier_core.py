"""The classifier without ROS: labels, receipts, the corrections store, retraining, versions,
and the one resampler (a stored correction featurises to the vector that was labelled)."""

from __future__ import annotations

import os
import sqlite3

import numpy as np
import pytest

from kroco_ros.core.recognition.classifier import BadWindow, SkillClassifier
from kroco_ros.core.recognition.corrections import CorrectionStore, StoreBusyError
from kroco_ros.core.recognition.dataset import Interaction, read_dataset, write_dataset
from kroco_ros.core.recognition.features import N_FEATURES, extract, resample_grid
from kroco_ros.core.recognition.model import SkillModel
from kroco_ros.core.recognition.receipt import IN_MODEL, REFUSED, STORED
from kroco_ros.core.samples import KROCO_RATE_HZ, Samples, resample
from support.windows import press_slide_model, receipts, synthetic_window


@pytest.fixture(scope='module')
def base_model():
    return press_slide_model(np.random.default_rng(0), 10, trained_on='test')


def _fresh(base_model):
    return SkillModel(C=100, trained_on='test').fit(
        base_model.training_features_, base_model.training_skills_
    )


def _classifier(base_model, tmp_path, **kw):
    store = CorrectionStore(tmp_path / 'corrections.sqlite')
    warnings = []
    c = SkillClassifier(_fresh(base_model), store, warn=lambda k, t: warnings.append(t), **kw)
    return c, store, warnings


# -- the one resampler --------------------------------------------------------------------
def test_one_grid_for_live_windows_stored_corrections_and_datasets():
    rng = np.random.default_rng(3)
    # The case: a 1.013 s window at 1 kHz (52 points live, 51 stored before).
    w = synthetic_window('press_and_slide', rng, rate=1000.0, dur=1.0135)
    live = resample_grid(w)
    stored = resample(w, KROCO_RATE_HZ)
    assert len(stored) == len(live[0]) == 52
    # The stored (dataset) rows lie on the live grid, with the same values to the bit,
    # and resampling them again changes nothing.
    for a, b in zip(live, (stored.position, stored.orientation, stored.force, stored.torque)):
        assert np.array_equal(a, b)
    again = resample_grid(Samples.from_kroco(stored.to_kroco()))
    for a, b in zip(live, again):
        assert np.array_equal(a, b)
    # So a 50 Hz export featurises like the live window, all but the duration (feature 0),
    # which a 50 Hz file can only give to the grid's 20 ms.
    z_live, z_rows = extract(w), extract(Samples.from_kroco(stored.to_kroco()))
    assert np.array_equal(z_live[1:], z_rows[1:])
    assert abs(z_live[0] - z_rows[0]) <= 0.5 / KROCO_RATE_HZ


def test_resample_keeps_gripper_and_grasp_status_on_the_grid():
    rng = np.random.default_rng(4)
    w = synthetic_window('press', rng, rate=1000.0, dur=1.0)
    r = resample(w, 50.0)
    assert np.allclose(r.t - r.t[0], np.arange(len(r)) / 50.0)
    assert r.gripper_width[0] < 0.02 and r.gripper_width[-1] > 0.98
    assert (r.grasp_status == -1).all() and r.grasp_status.dtype == np.int8
    assert len(resample(w.slice(0, 1), 50.0)) == 1


# -- labels and corrections --------------------------------------------------------------
def test_label_remembers_and_a_stored_correction_featurises_to_the_labelled_vector(
    base_model, tmp_path
):
    rng = np.random.default_rng(1)
    c, store, warnings = _classifier(base_model, tmp_path)
    w = synthetic_window('press', rng, rate=1000.0, dur=1.0135)
    label = c.label(w, 7)
    other = 'press' if label.skill == 'press_and_slide' else 'press_and_slide'
    assert label.model_version == 1
    assert label.confidence == pytest.approx(label.probabilities.max())
    # The model's own novelty, and the flag that follows from it (contract: above 1).
    assert label.novelty >= 0.0 and label.unfamiliar == (label.novelty > 1.0)
    assert label.candidates(2)[0] == (label.skill, label.confidence)
    every = []
    (r,) = receipts(c, [(7, other, 123)], every)
    # Stored: no model contains it yet (version 0); then the retraining's model does.
    assert r.stored and not r.confirmed and r.reason == '' and r.model_version == 0
    assert r.status == STORED and r.window_id == 7 and r.stamp_ns == 123
    (stored,) = list(store.corrections())
    assert np.array_equal(stored.features, extract(w))
    assert np.array_equal(extract(stored.window), extract(w))  # the same window, to the bit
    assert np.array_equal(stored.window.t, w.t)
    assert stored.predicted == label.skill and stored.skill == other
    assert c.wait_idle(60)
    assert c.model.model_version == 2 and c.model.n_training_windows_ == 21
    assert [(x.status, x.model_version, x.stamp_ns) for x in every] == [
        (STORED, 0, 123),
        (IN_MODEL, 2, 123),
    ]
    assert (tmp_path / 'model.npz').exists()
    assert SkillModel.load(tmp_path / 'model.npz').model_version == 2
    c.close()
    store.close()
    assert not warnings


def test_the_labels_whole_window_checks_decide_as_the_per_sample_ones():
    """label() checks a window with whole-array reductions (Samples.all_finite, the
    largest wrench component before any norm): the verdicts must be those of the
    per-sample mask and of the exact largest norm, also at the limit itself."""
    from kroco_ros.core.recognition.window_checks import _below, _peak_norm
    from kroco_ros.core.samples import GRASP_UNKNOWN, SAMPLE_FIELDS

    rng = np.random.default_rng(11)
    w = synthetic_window('press', rng)
    verdicts = set()
    for trial in range(300):
        fields = {f: np.array(getattr(w, f), copy=True) for f in SAMPLE_FIELDS}
        for _ in range(rng.integers(0, 3)):
            f = ('t', 'position', 'orientation', 'force', 'torque', 'gripper_width')[
                rng.integers(6)
            ]
            flat = fields[f].reshape(-1)
            flat[rng.integers(len(flat))] = (np.nan, np.inf, -np.inf, 1e308)[rng.integers(4)]
        if trial % 3 == 0:  # no gripper source: a NaN width is legal where UNKNOWN
            unknown = rng.random(len(w)) < 0.5
            fields['grasp_status'][unknown] = GRASP_UNKNOWN
            fields['gripper_width'][unknown] = np.nan
        s = Samples(*(fields[f] for f in SAMPLE_FIELDS))
        verdicts.add(s.all_finite())
        assert s.all_finite() == bool(s.finite_mask().all())
    assert verdicts == {True, False}
    for limit in (200.0, 2000.0):
        for _ in range(200):
            v = rng.normal(0, 1, (50, 3)) * rng.uniform(0.1, 2.0, 3)
            v *= limit / _peak_norm(v) * rng.choice([0.5, 0.9, 1.0, 1.0 + 1e-15, 1.1])
            exact = bool(np.sqrt(np.einsum('ij,ij->i', v, v)).max() <= limit)
            assert _below(v, limit) == exact


def test_a_label_refuses_what_a_value_by_value_check_refuses_for_the_same_reason(base_model):
    """label() reads the pose only through the resampled grid and the wrench only through
    its largest components: a NaN, an inf or a huge value anywhere (at 50 Hz, on the grid
    as it is, and at 1 kHz, bin-averaged) must give the verdict of checking every value
    first: 'nan' before 'limit' before 'order' (of the times) before 'measure', and a label
    only for a clean window."""
    from kroco_ros.core.recognition.join import MAX_FORCE_N, MAX_TORQUE_NM
    from kroco_ros.core.recognition.window_checks import _peak_norm
    from kroco_ros.core.samples import SAMPLE_FIELDS

    c = SkillClassifier(base_model, retrain=False)
    rng = np.random.default_rng(12)
    kinds = set()
    for trial in range(240):
        w = synthetic_window('press_and_slide', rng, rate=(50.0, 1000.0)[trial % 2], dur=1.0)
        fields = {f: np.array(getattr(w, f), copy=True) for f in SAMPLE_FIELDS}
        for _ in range(rng.integers(0, 3)):
            f = ('position', 'orientation', 'force', 'torque', 'gripper_width', 't')[
                rng.integers(6) if trial % 4 else rng.integers(2)  # the pose, most of all
            ]
            flat = fields[f].reshape(-1)
            flat[rng.integers(len(flat))] = (np.nan, np.inf, -np.inf, 1e308, -3e4)[rng.integers(5)]
        s = Samples(*(fields[f] for f in SAMPLE_FIELDS))
        if not s.finite_mask().all():
            expected = 'nan'
        elif _peak_norm(s.force) > MAX_FORCE_N or _peak_norm(s.torque) > MAX_TORQUE_NM:
            expected = 'limit'
        elif not (np.diff(s.t) > 0).all():
            expected = 'order'
        else:
            try:
                extract(s)
                expected = 'label'
            except ValueError:
                expected = 'measure'
        try:
            c.label(s, trial)
            got = 'label'
        except BadWindow as e:
            got = e.kind
        assert got == expected, (trial, got, expected)
        kinds.add(got)
    assert kinds >= {'nan', 'limit', 'measure', 'label'}, kinds
    c.close()


def test_refusals_each_get_a_receipt_with_the_reason(base_model, tmp_path):
    rng = np.random.default_rng(2)
    c, store, warnings = _classifier(base_model, tmp_path)
    c.label(synthetic_window('press', rng), 1)
    got = receipts(c, [(999, 'press', 1), (1, 'juggle', 2), (1, '  ', 3), (1, 'press', 4)])
    by = {r.stamp_ns: r for r in got}
    assert not by[1].stored and 'unknown window 999' in by[1].reason
    assert not by[2].stored and "unknown skill 'juggle'" in by[2].reason
    assert not by[3].stored and by[3].reason == 'empty skill'
    assert by[4].stored and by[4].confirmed and by[4].status == STORED  # an acceptance
    assert all(r.model_version == 0 and r.status == REFUSED for r in got if not r.stored)
    assert len(store) == 1 and len(warnings) == 3
    with pytest.raises(BadWindow):
        c.label(synthetic_window('press', rng).slice(0, 1), 2)
    c.close()
    store.close()


def test_a_burst_is_coalesced_and_a_new_skill_becomes_a_class(base_model, tmp_path):
    rng = np.random.default_rng(5)
    c, store, _ = _classifier(base_model, tmp_path, cache_size=2000)
    for i in range(300):
        c.label(synthetic_window('contour' if i % 3 == 0 else 'press', rng), i)
    items = [(i, 'contour' if i % 3 == 0 else 'press', i) for i in range(300)]
    every = []
    got = receipts(c, items, every)
    assert len(got) == 300 and all(r.stored for r in got)
    assert c.wait_idle(120)
    assert len(store) == 300
    assert 'contour' in c.model.classes_
    # Far fewer retrainings than corrections, each +1, and the last includes them all.
    assert 1 <= c.retrainings < 300
    assert c.model.model_version == 1 + c.retrainings
    # Each correction is told once which version contains it; the last has them all.
    in_model = {r.stamp_ns: r.model_version for r in every if r.status == IN_MODEL}
    assert sorted(in_model) == list(range(300)) and len(every) == 600
    # ... and always after its first receipt, also when its retraining ends first.
    first_at = {r.stamp_ns: i for i, r in enumerate(every) if r.status == STORED}
    assert all(first_at[r.stamp_ns] < i for i, r in enumerate(every) if r.status == IN_MODEL)
    assert max(in_model.values()) == c.model.model_version and min(in_model.values()) >= 2
    assert c.model.n_training_windows_ == 20 + 300
    c.close()
    store.close()


def test_a_wish_for_rows_the_model_already_has_makes_no_new_version(base_model, tmp_path):
    # A correction stored just as a retraining reads the store is in that retraining; its
    # own wish for one must not make a version that contains nothing new (a CI flake).
    rng = np.random.default_rng(7)
    c, store, _ = _classifier(base_model, tmp_path)
    c.label(synthetic_window('press', rng), 1)
    receipts(c, [(1, 'contour', 1)])
    assert c.wait_idle(60)
    v, n = c.model.model_version, c.retrainings
    with c._lock:  # the late wish of the row the last retraining took
        c._retrain_wanted = True
        c._idle.notify_all()
    assert c.wait_idle(60)
    assert (c.model.model_version, c.retrainings) == (v, n)
    ok, why, now = c.rollback(v)  # the same rows, asked for again on purpose, retrain
    assert ok, why
    assert now == v + 1 and c.retrainings == n + 1
    c.close()
    store.close()


def test_model_version_never_goes_back_across_restarts_and_model_files(base_model, tmp_path):
    rng = np.random.default_rng(6)
    c, store, _ = _classifier(base_model, tmp_path)
    c.label(synthetic_window('press', rng), 1)
    receipts(c, [(1, 'press_and_slide', 1)])
    assert c.wait_idle(60)
    v = c.model.model_version
    c.close()
    store.close()
    # A restart with the same (version 1) model file: retrains on the stored correction.
    c, store, _ = _classifier(base_model, tmp_path)
    assert c.wait_idle(60) and c.model.model_version == v + 1
    assert c.model.n_training_windows_ == 21
    c.close()
    store.close()
    # A different model file (version 1 too) on the same store: never below what was seen.
    os.remove(tmp_path / 'model.npz')
    c, store, _ = _classifier(base_model, tmp_path, retrain=False)
    assert c.model.model_version >= v + 1
    c.close()
    store.close()


def test_two_classifiers_on_one_store_the_second_is_refused(tmp_path):
    store = CorrectionStore(tmp_path / 'c.sqlite')
    with pytest.raises(StoreBusyError, match='in use by another classifier'):
        CorrectionStore(tmp_path / 'c.sqlite')
    store.close()
    CorrectionStore(tmp_path / 'c.sqlite').close()  # free again once closed


def test_a_full_disk_refuses_with_a_receipt_and_the_next_correction_is_stored(base_model, tmp_path):
    rng = np.random.default_rng(7)
    c, store, warnings = _classifier(base_model, tmp_path)
    c.label(synthetic_window('press', rng), 1)
    c.label(synthetic_window('press', rng), 2)
    real_add = store.add

    def full(*a, **k):
        raise sqlite3.OperationalError('database or disk is full')

    store.add = full
    (r,) = receipts(c, [(1, 'press_and_slide', 1)])
    assert not r.stored and 'disk is full' in r.reason and warnings
    store.add = real_add
    (r,) = receipts(c, [(2, 'press_and_slide', 2)])
    assert r.stored
    assert c.wait_idle(60) and c.model.model_version == 2
    c.close()
    store.close()


def _fill_up(path) -> int:
    """Write `path` until the filesystem refuses (the kernel's ENOSPC); bytes written."""
    import errno

    fd = os.open(path, os.O_WRONLY | os.O_CREAT, 0o644)
    n = 0
    try:
        for chunk in (1 << 16, 1 << 12, 1):
            while True:
                try:
                    n += os.write(fd, b'\0' * chunk)
                except OSError as e:
                    if e.errno != errno.ENOSPC:
                        raise
                    break
    finally:
        os.close(fd)
    return n


def test_a_full_filesystem_under_the_store_refuses_and_loses_nothing(base_model, small_filesystem):
    """A real full disk, not an injected error: the store on a 2 MiB tmpfs that is then
    filled to the last byte. The next correction is refused with a receipt saying why and
    a warning (and one for a window labelled meanwhile, which cannot be kept for after a
    restart); nothing stored before is lost, the store stays readable (also by a
    reader beside the classifier), a model save fails whole (the old file stays, no
    temporary file); once space is freed the next correction is stored and retrained on."""
    disk = small_filesystem('2m')
    rng = np.random.default_rng(8)
    store = CorrectionStore(disk / 'corrections.sqlite')
    warnings = []
    c = SkillClassifier(
        _fresh(base_model), store, warn=lambda kind, text: warnings.append((kind, text))
    )
    for wid in range(1, 5):
        c.label(synthetic_window('press', rng), wid)
    got = receipts(c, [(1, 'press_and_slide', 1), (2, 'press_and_slide', 2)])
    assert all(r.stored for r in got)
    assert c.wait_idle(60)
    v = c.model.model_version  # 2, or 3 when the two were not coalesced into one retraining
    saved = c.retrained_model_path
    assert v in (2, 3) and saved.parent == disk and SkillModel.load(saved).model_version == v

    assert _fill_up(disk / 'filler') > 0
    assert c.label(synthetic_window('press', rng), 5).skill  # labels go on; the window is not kept
    (r,) = receipts(c, [(3, 'press_and_slide', 3)])
    assert not r.stored and r.model_version == 0
    assert r.reason.startswith('could not be stored') and 'full' in r.reason, r.reason
    assert [k for k, _ in warnings] == ['keep', 'store'], warnings
    assert 'window 5' in warnings[0][1] and 'window 3' in warnings[1][1]
    with pytest.raises(OSError, match='No space left on device'):
        c.model.save(saved)  # what a retraining on a full disk meets
    assert SkillModel.load(saved).model_version == v and not list(disk.glob('*.tmp'))
    reader = CorrectionStore(disk / 'corrections.sqlite', readonly=True)
    assert [x.stamp_ns for x in reader.corrections(with_windows=False)] == [1, 2]
    reader.close()

    (disk / 'filler').unlink()
    every = []
    (r,) = receipts(c, [(4, 'press_and_slide', 4)], every)
    assert r.stored and r.model_version == 0
    assert c.wait_idle(60) and c.model.model_version == v + 1
    assert every[-1].status == IN_MODEL and every[-1].model_version == v + 1
    c.close()
    store.close()
    again = CorrectionStore(disk / 'corrections.sqlite')
    assert not again.warning
    assert [x.stamp_ns for x in again.corrections(with_windows=False)] == [1, 2, 4]
    assert SkillModel.load(saved).model_version == v + 1 and not list(disk.glob('*.tmp'))
    again.close()


def test_the_earlier_corrections_h5_is_imported_once_and_exported(base_model, tmp_path):
    rng = np.random.default_rng(8)
    rows = [resample(synthetic_window('press_and_slide', rng), KROCO_RATE_HZ) for _ in range(3)]
    items = [
        Interaction(
            str(i), 'press_and_slide', r, '', '', {'window_id': 10 + i, 'predicted': 'press'}
        )
        for i, r in enumerate(rows)
    ]
    write_dataset(tmp_path / 'corrections.h5', items, attrs={'kind': 'kroco_ros corrections'})
    store = CorrectionStore(tmp_path / 'corrections.sqlite')
    assert store.imported == 3 and len(store) == 3
    store.close()
    store = CorrectionStore(tmp_path / 'corrections.sqlite')
    assert store.imported == 0 and len(store) == 3  # once only
    n = store.export(tmp_path / 'out.h5')
    store.close()
    ds = read_dataset(tmp_path / 'out.h5')
    assert n == 3 and [it.skill for it in ds.interactions] == ['press_and_slide'] * 3
    assert ds.interactions[0].attrs['window_id'] == 10
    assert np.allclose(ds.interactions[0].samples.to_kroco(), rows[0].to_kroco())


def test_a_window_labelled_before_a_restart_can_still_be_corrected(base_model, tmp_path):
    rng = np.random.default_rng(9)
    c, store, _ = _classifier(base_model, tmp_path, cache_size=3)
    windows = {i: synthetic_window('press', rng) for i in range(5)}
    labels = {i: c.label(w, i) for i, w in windows.items()}
    c.close()
    store.close()
    c, store, _ = _classifier(base_model, tmp_path, cache_size=3)
    got = receipts(c, [(0, 'press_and_slide', 1), (4, 'press_and_slide', 2)])
    by = {r.window_id: r for r in got}
    assert not by[0].stored and 'unknown window 0' in by[0].reason  # beyond the last 3
    assert by[4].stored
    (stored,) = list(store.corrections())
    assert np.array_equal(stored.features, extract(windows[4]))
    assert np.array_equal(stored.window.force, windows[4].force)
    assert stored.predicted == labels[4].skill
    c.close()
    store.close()


def test_the_latest_verdict_on_a_window_is_what_retraining_uses(base_model, tmp_path):
    rng = np.random.default_rng(10)
    c, store, _ = _classifier(base_model, tmp_path)
    c.label(synthetic_window('press', rng), 1)
    c.label(synthetic_window('press', rng), 2)
    got = receipts(
        c,
        [(1, 'press', 1), (1, 'press_and_slide', 2), (2, 'press', 3), (2, 'press', 4)],
    )
    assert all(r.stored for r in got) and len(store) == 4  # every verdict is kept
    Z, skills = store.training_set()
    assert skills == ['press_and_slide', 'press'] and Z.shape == (
        2,
        N_FEATURES,
    )  # window 1 as last said, window 2 once
    assert c.wait_idle(60) and c.model.n_training_windows_ == 22
    c.close()
    store.close()
