"""The skill model: API the classifier node uses, files, retraining, refusals."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from kroco_ros.core.recognition.features import FEATURE_NAMES, N_FEATURES, extract, extract_many
from kroco_ros.core.recognition.model import SkillModel, default_model_path
from kroco_ros.core.recognition.model_file import ModelError
from kroco_ros.core.recognition.segmentation import segment
from kroco_ros.core.samples import Samples
from kroco_ros.core.skills import SKILLS
from support.synthetic_skills import make_interactions, random_demo


def _longest(s: Samples) -> Samples:
    return max(segment(s), key=lambda w: w.duration)


@pytest.fixture(scope='module')
def data():
    its = make_interactions(8, seed=21)
    wins = [_longest(it.samples) for it in its]
    return extract_many(wins), [it.skill for it in its], wins


@pytest.fixture(scope='module')
def model(data):
    Z, skills, _ = data
    return SkillModel(trained_on='synthetic test set').fit(Z, skills)


def test_api_fields(model, data):
    Z, _skills, _ = data
    assert list(model.classes_) == list(SKILLS)  # all eight, in KROCO order
    assert list(model.feature_names) == list(FEATURE_NAMES)
    assert model.model_version == 1
    assert model.trained_on == 'synthetic test set'
    assert model.n_training_windows_ == len(Z)
    assert model.C_ in (1.0, 10.0, 100.0, 1000.0)
    assert 'c_search' in model.metadata()


def test_predict_gives_a_skill_and_probabilities(model, data):
    _, skills, wins = data
    right = 0
    for w, truth in zip(wins, skills):
        v = model.label(w)
        skill, probs = v.skill, v.probabilities
        assert skill in model.classes_
        assert probs.shape == (len(model.classes_),)
        assert probs.sum() == pytest.approx(1.0) and (probs >= 0).all()
        assert skill == model.classes_[int(np.argmax(probs))]
        right += skill == truth
    assert right / len(wins) > 0.9


def test_new_demonstrations_are_recognised(model):
    rng = np.random.default_rng(99)
    right = n = 0
    for _ in range(3):
        for skill in SKILLS:
            got = model.label(_longest(random_demo(skill, rng).sample(1000.0, rng))).skill
            right += got == skill
            n += 1
    assert right / n >= 0.85


def test_fast_path_matches_the_pipeline(model, data):
    """The single-window numpy path computes the Pipeline's own numbers (to rounding), on
    the training windows and on windows the model never saw."""
    Z, _, _ = data
    assert model.fast_path_ is not None
    rng = np.random.default_rng(5)
    new = extract_many(
        [_longest(random_demo(s, rng).sample(200.0, rng)) for s in SKILLS for _ in range(2)]
    )
    for rows in (Z, new):
        ref = model.predict_proba(rows)
        fast = np.vstack([model.predict_proba(z[None]) for z in rows])  # one row: numpy
        np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-9)


def test_platt_fit_gives_what_libsvm_gave(data):
    """The own Platt calibration replaces SVC(probability=True) (deprecated in
    scikit-learn 1.9): while that still exists, the two must tell the same story (libsvm
    draws its own CV folds, so the numbers differ a little)."""
    import warnings

    from sklearn.preprocessing import MinMaxScaler
    from sklearn.svm import SVC

    Z, skills, _ = data
    y = np.array([SKILLS.index(s) for s in skills])
    X = MinMaxScaler().fit_transform(Z)
    ours = SkillModel(C=100).fit(Z, skills).predict_proba(Z)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        try:
            libsvm = SVC(C=100, probability=True, random_state=0).fit(X, y).predict_proba(X)
        except (TypeError, ValueError):
            pytest.skip('this scikit-learn has no SVC(probability=True) any more')
    assert np.abs(ours - libsvm).max(axis=1).mean() < 0.05
    assert (np.argmax(ours, axis=1) == np.argmax(libsvm, axis=1)).mean() > 0.95


def test_format_version_1_files_still_load(model, data, tmp_path):
    """A version 1 file (libsvm's probabilities) holds the same arrays: it loads, re-fitted
    with this version's calibration and novelty."""
    Z, _, _ = data
    path = model.save(tmp_path / 'v2.npz')
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(str(arrays['metadata']))
    meta['format_version'] = 1
    for k in ('novelty',):
        meta.pop(k)
    arrays['metadata'] = np.array(json.dumps(meta))
    np.savez(tmp_path / 'v1.npz', **arrays)
    old = SkillModel.load(tmp_path / 'v1.npz')
    np.testing.assert_array_equal(old.predict_proba(Z), model.predict_proba(Z))
    np.testing.assert_array_equal(old.novelty(Z), model.novelty(Z))


def test_two_skill_model(data):
    Z, skills, wins = data
    keep = [i for i, s in enumerate(skills) if s in ('press', 'turn')]
    m = SkillModel(C=100).fit(Z[keep], [skills[i] for i in keep])
    assert list(m.classes_) == ['press', 'turn'] and m.fast_path_ is not None
    np.testing.assert_allclose(
        np.vstack([m.predict_proba(z[None]) for z in Z[keep]]), m.predict_proba(Z[keep]), atol=2e-2
    )
    assert all(m.label(wins[i]).skill == skills[i] for i in keep)


def test_one_skill_model_always_says_it(data):
    Z, skills, wins = data
    keep = [i for i, s in enumerate(skills) if s == 'touch']
    m = SkillModel().fit(Z[keep], ['touch'] * len(keep))
    v = m.label(wins[0])
    assert v.skill == 'touch' and v.probabilities.tolist() == [1.0]


def test_features_of_a_too_short_window_raise(model):
    w = Samples(
        np.array([0.0]),
        np.zeros((1, 3)),
        np.array([[0, 0, 0, 1.0]]),
        np.ones((1, 3)),
        np.zeros((1, 3)),
        np.zeros(1),
        np.zeros(1, np.int8),
    )
    with pytest.raises(ValueError, match='at least 2 samples'):
        extract(w)
    with pytest.raises(ValueError, match='at least 2 samples'):
        model.label(w)


def test_save_load_roundtrip_is_exact(model, data, tmp_path):
    Z, _, wins = data
    path = model.save(tmp_path / 'm.npz')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['m.npz']  # no temp file left
    m2 = SkillModel.load(path)
    assert (
        list(m2.classes_),
        m2.feature_names,
        m2.model_version,
        m2.trained_on,
        m2.n_training_windows_,
        m2.C_,
    ) == (
        list(model.classes_),
        model.feature_names,
        model.model_version,
        model.trained_on,
        model.n_training_windows_,
        model.C_,
    )
    np.testing.assert_array_equal(m2.predict_proba(Z), model.predict_proba(Z))
    for w in wins[:8]:
        assert m2.label(w).skill == model.label(w).skill
    with np.load(path, allow_pickle=False) as npz:  # no pickles inside
        meta = json.loads(str(npz['metadata']))
    for key in (
        'format_version',
        'kroco_ros_version',
        'skills',
        'feature_names',
        'trained_on',
        'n_training_windows',
        'model_version',
        'hyperparameters',
    ):
        assert key in meta


def test_save_replaces_atomically(model, tmp_path, monkeypatch):
    path = tmp_path / 'm.npz'
    model.save(path)
    before = path.read_bytes()

    def boom(*a, **k):
        raise OSError('disk full')

    monkeypatch.setattr('os.replace', boom)
    with pytest.raises(OSError, match='disk full'):
        model.retrained(np.zeros((0, N_FEATURES)), []).save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ['m.npz']


def test_retrained_adds_windows_and_a_new_skill(data):
    Z, skills, wins = data
    keep = [i for i, s in enumerate(skills) if s != 'push']
    base = SkillModel(C=100, trained_on='base.h5').fit(Z[keep], [skills[i] for i in keep])
    assert 'push' not in base.classes_
    pushes = [i for i, s in enumerate(skills) if s == 'push']
    m2 = base.retrained(Z[pushes], ['push'] * len(pushes))
    assert m2.model_version == base.model_version + 1
    assert m2.n_training_windows_ == base.n_training_windows_ + len(pushes)
    assert list(m2.classes_) == list(SKILLS)  # push slotted in KROCO order
    assert base.n_training_windows_ == len(keep) and 'push' not in base.classes_  # unchanged
    assert sum(m2.label(wins[i]).skill == 'push' for i in pushes) >= len(pushes) - 1
    m3 = m2.retrained(Z[:1], [skills[0]])
    assert m3.model_version == 3 and 'base.h5' in m3.trained_on
    with pytest.raises(ValueError, match='2 extra feature rows but 1 skills'):
        base.retrained(Z[:2], ['push'])
    with pytest.raises(ValueError, match="unknown skill 'no_such_skill'"):
        base.retrained(Z[:1], ['no_such_skill'])


def test_out_of_fold_decision_in_numpy_equals_libsvms(data):
    """The calibration folds' decision values come from a numpy evaluation of each fold's
    SVM (`RbfOvo`), not from SVC.decision_function: the same numbers to rounding, also
    for a fold without some skill and for two skills (scikit-learn's flipped binary sign)."""
    from sklearn.preprocessing import MinMaxScaler

    from kroco_ros.core.recognition import svm as M

    Z, skills, _ = data
    y = np.array([SKILLS.index(s) for s in skills])
    X = MinMaxScaler().fit_transform(Z)
    classes = np.unique(y)
    compared = 0
    for rows in (y != classes[0], np.isin(y, classes[:2]), np.ones(len(y), bool)):
        svm = M._svc(100.0, 'scale').fit(X[rows], y[rows])
        ours = M._ovo_decision(svm, X, classes, fit_rows=X[rows])
        ref = M._ovo_decision(svm, X, classes)
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)
        compared += int((np.abs(ref) > 1e-3).sum())
    assert compared > 1000


def test_fitting_threads_do_not_change_the_model(data, monkeypatch):
    """The calibration folds and the final fit run on FIT_THREADS threads; each writes only
    its own rows, so the model is the same to the bit with one thread or two: the same
    rows give the same model."""
    from kroco_ros.core.recognition import svm as M

    Z, skills, _ = data
    models = []
    for threads in (1, 2, 2):
        monkeypatch.setattr(M, 'FIT_THREADS', threads)
        models.append(SkillModel(C=100).fit(Z, skills).retrained(Z[:5], skills[:5]))
    ref = models[0].pipeline_.named_steps['svm']
    for m in models[1:]:
        svm = m.pipeline_.named_steps['svm']
        assert np.array_equal(svm.A_, ref.A_) and np.array_equal(svm.B_, ref.B_)
        assert np.array_equal(svm.svm_.dual_coef_, ref.svm_.dual_coef_)
        assert np.array_equal(m.predict_proba(Z), models[0].predict_proba(Z))


def test_pipeline_on_raw_windows(data):
    """The Table I extractor as the first Pipeline step: fit and predict on windows."""
    from kroco_ros.core.recognition.svm import make_pipeline, quiet_small_folds

    _, skills, wins = data
    y = np.array([SKILLS.index(s) for s in skills])
    with quiet_small_folds():
        pipe = make_pipeline(100.0, with_features=True).fit(wins, y)
    assert (pipe.predict(wins) == y).mean() > 0.9


def test_fit_on_features_of_windows(data):
    _, skills, wins = data
    m = SkillModel(C=10, trained_on='w').fit(extract_many(wins[:16]), skills[:16])
    assert m.C_ == 10 and m.n_training_windows_ == 16


def _write_npz(path: Path, **arrays) -> None:
    np.savez(path, **arrays)


@pytest.mark.parametrize(
    'case',
    [
        'missing',
        'directory',
        'garbage',
        'truncated',
        'no_metadata',
        'not_ours',
        'format_version',
        'features_version',
        'nan',
        'shape',
        'unknown_skill',
        'count',
        'int8',
        'float32',
    ],
)
def test_bad_model_files_are_refused_in_one_line(case, model, tmp_path):
    path = tmp_path / 'bad.npz'
    good = tmp_path / 'good.npz'
    model.save(good)
    with np.load(good) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(str(arrays['metadata']))
    if case == 'missing':
        pass
    elif case == 'directory':
        path.mkdir()
    elif case == 'garbage':
        path.write_bytes(b'this is not a model')
    elif case == 'truncated':
        path.write_bytes(good.read_bytes()[:200])
    elif case == 'no_metadata':
        _write_npz(path, features=arrays['features'], skills=arrays['skills'])
    else:
        if case == 'not_ours':
            meta['format'] = 'something else'
        elif case == 'format_version':
            meta['format_version'] = 99
        elif case == 'features_version':
            meta['feature_names'] = meta['feature_names'][::-1]
        elif case == 'nan':
            arrays['features'] = arrays['features'].copy()
            arrays['features'][0, 0] = np.nan
        elif case == 'shape':
            arrays['features'] = arrays['features'][:, :29]
        elif case == 'unknown_skill':
            arrays['skills'] = arrays['skills'].copy()
            arrays['skills'][0] = 'juggle'
        elif case == 'count':
            meta['n_training_windows'] = 3
        elif case in ('int8', 'float32'):  # cast on the way: every number still in range
            arrays['features'] = arrays['features'].astype(case)
        arrays['metadata'] = np.array(json.dumps(meta))
        _write_npz(path, **arrays)
    with pytest.raises(ModelError) as e:
        SkillModel.load(path)
    msg = str(e.value)
    assert str(path) in msg and '\n' not in msg
    if case in ('int8', 'float32'):
        assert f'features of type {case}' in msg and 'written as float64' in msg


def test_shipped_default_model_loads_and_labels():
    path = default_model_path()
    assert path.parent.name == 'data' and path.suffix == '.npz'
    m = SkillModel.load(path)
    assert set(m.classes_) <= set(SKILLS) and len(m.classes_) == 8
    assert m.n_training_windows_ >= 100
    rng = np.random.default_rng(0)
    v = m.label(_longest(random_demo('press', rng).sample(1000.0, rng)))
    assert v.skill in m.classes_ and v.probabilities.sum() == pytest.approx(1.0)


def test_file_is_an_npz_zip_without_pickles(model, tmp_path):
    path = model.save(tmp_path / 'm.npz')
    with zipfile.ZipFile(path) as z:
        assert sorted(z.namelist()) == ['features.npy', 'metadata.npy', 'skills.npy']


# -- novelty ------------------------------------------------------------------------


@pytest.fixture(scope='module')
def shipped_windows():
    from kroco_ros.core.recognition.dataset import read_dataset
    from kroco_ros.core.recognition.training import windows_from_dataset

    path = default_model_path().parent / 'kroco_sim.h5'
    tw = windows_from_dataset(read_dataset(path))
    return tw.features, np.array(tw.skills), tw.windows


# Measured on the shipped dataset (800 windows of 20 December, with the teaching-style
# families; the same split as bench/bench_novelty.py), the rate of windows flagged
# unfamiliar when their skill was held out of training, and (false flags) of the held-out
# quarter of the trained skills' windows: turn 1.00 (0.024), hand_over 0.45 (0.006), push
# 0.38 (0.012), insert 0.26 (0.012), press_and_slide 0.21 (0.006), contour 0.16 (0.012),
# press 0.14 (0.018), touch 0.00 (0.012). The families widen every skill's feature
# ranges, so fewer unknown windows fall outside them than on the dataset before (turn
# 1.00, press_and_slide 0.96, hand_over 0.93, insert 0.56, press 0.48 at about 0.03 false
# flags): issue 19 item 4 calibrates the flag on held-out groups. The bounds leave a
# margin on what was measured; touch lies inside press's ranges, so only its false flags
# are bounded (docs/recognition.md).
@pytest.mark.parametrize(
    ('held_out', 'at_least'),
    [
        ('turn', 0.9),
        ('hand_over', 0.35),
        ('push', 0.28),
        ('insert', 0.18),
        ('press_and_slide', 0.14),
        ('contour', 0.1),
        ('press', 0.08),
        ('touch', 0.0),
    ],
)
def test_windows_of_a_skill_held_out_of_training_are_unfamiliar(
    shipped_windows, held_out, at_least
):
    Z, skills, windows = shipped_windows
    test = np.random.default_rng(0).random(len(skills)) < 0.25
    train = (skills != held_out) & ~test
    m = SkillModel(C=100).fit(Z[train], list(skills[train]))
    assert held_out not in m.classes_
    novel = m.novelty(Z[skills == held_out])
    familiar = m.novelty(Z[(skills != held_out) & test])
    assert (novel > 1).mean() >= at_least
    assert (familiar > 1).mean() <= 0.07
    assert (familiar >= 0).all() and np.median(familiar) < 0.5
    # Through the single-window path as the classifier node calls it.
    w = windows[np.flatnonzero(skills == held_out)[0]]
    v = m.label(w)
    assert v.novelty == pytest.approx(float(m.novelty(extract(w)[None])[0])) and v.unfamiliar == (
        v.novelty > 1
    )
    assert v.confidence == pytest.approx(float(v.probabilities.max()))


def test_novelty_of_small_and_one_skill_models(data):
    Z, skills, _ = data
    touch = [i for i, s in enumerate(skills) if s == 'touch']
    one = SkillModel().fit(Z[touch], ['touch'] * len(touch))
    assert one.novelty(Z[touch]).max() <= 1.0 and one.novelty(Z).max() > 1.0
    # A skill added by a single correction: measured against that one window.
    m = SkillModel().fit(Z[touch], ['touch'] * len(touch)).retrained(Z[-1:], [skills[-1]])
    assert np.isfinite(m.novelty(Z)).all() and m.novelty(Z[-1:])[0] <= 1.0
    single = SkillModel().fit(Z[:1], skills[:1])
    assert single.novelty(Z).tolist() == [0.0] * len(Z)
    with pytest.raises(ValueError, match='NaN'):
        m.novelty(np.full((1, N_FEATURES), np.nan))


# -- scikit-learn's estimator contract ---------------------------------------------------


@pytest.mark.parametrize(
    'check',
    [
        'check_no_attributes_set_in_init',
        'check_parameters_default_constructible',
        'check_get_params_invariance',
        'check_set_params',
        'check_estimator_cloneable',
        'check_estimator_repr',
        'check_mixin_order',
        'check_do_not_raise_errors_in_init_or_set_params',
        'check_estimators_unfitted',
        'check_fit1d',
        'check_supervised_y_no_nan',
    ],
)
def test_scikit_learn_estimator_checks(check):
    """scikit-learn's own checks of the estimator contract that need no data of theirs:
    the rest fit on random X of 2-10 columns and integer y, which a model of the 30 Table
    I features and named skills refuses (the data checks below run on our windows)."""
    from sklearn.utils import estimator_checks

    getattr(estimator_checks, check)('SkillModel', SkillModel(C=100))


def test_fit_follows_the_estimator_contract(data):
    """fit returns the estimator, sets only attributes ending in '_', leaves the
    parameters as given, and fitting twice gives the same model; clone is unfitted."""
    from sklearn.base import clone
    from sklearn.exceptions import NotFittedError

    Z, skills, _ = data
    m = SkillModel(C=100, trained_on='t', extra_metadata={'k': 1})
    params, before = m.get_params(deep=False), set(vars(m))
    assert m.fit(Z, skills) is m
    added = set(vars(m)) - before
    assert added and all(a.endswith('_') for a in added), added
    assert m.get_params(deep=False) == params and m.C == 100 and m.n_features_in_ == N_FEATURES
    p1 = m.predict_proba(Z)
    np.testing.assert_array_equal(m.fit(Z, skills).predict_proba(Z), p1)
    c = clone(m)
    assert c.get_params() == m.get_params() and not hasattr(c, 'classes_')
    with pytest.raises(NotFittedError):
        c.predict(Z)
    assert m.score(Z, skills) == np.mean(m.predict(Z) == np.array(skills)) > 0.9
    order = np.random.default_rng(3).permutation(len(Z))
    np.testing.assert_array_equal(m.predict(Z[order]), m.predict(Z)[order])
    with pytest.raises(ValueError, match=rf'\(n, {N_FEATURES}\)'):
        m.predict(Z[0])  # one window is a batch of one row: Z[:1]
