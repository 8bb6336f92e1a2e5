"""Training windows from a dataset, `kroco train`, `kroco evaluate`, and their refusals."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from kroco_ros.cli import main
from kroco_ros.core.recognition.dataset import Interaction, read_dataset, write_dataset
from kroco_ros.core.recognition.features import N_FEATURES
from kroco_ros.core.recognition.model import SkillModel
from kroco_ros.core.recognition.training import windows_from_dataset
from kroco_ros.core.samples import Samples
from kroco_ros.core.skills import SKILLS
from support.synthetic_skills import make_interactions

SHIPPED = Path(__file__).resolve().parents[2] / 'src' / 'kroco_ros' / 'data' / 'kroco_sim.h5'


#: The teaching-style families of the k-th entry of each skill in the small dataset: two
#: thirds plain, families overlapping as the simulator's do ('wall+search').
FAMILIES = {3: 'wall', 4: 'search', 5: 'wall+search'}


def _with_families(its: list[Interaction]) -> list[Interaction]:
    seen: dict[str, int] = {}
    for it in its:
        k = seen[it.skill] = seen.get(it.skill, -1) + 1
        if k in FAMILIES:
            it.attrs['family'] = FAMILIES[k]
    return its


@pytest.fixture(scope='module')
def dataset(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp('ds') / 'small.h5'
    write_dataset(path, _with_families(make_interactions(6, seed=5)))
    return path


def _free_motion(n: int = 100) -> Samples:
    t = np.arange(n) / 50.0
    return Samples(
        t,
        np.zeros((n, 3)),
        np.tile([0, 0, 0, 1.0], (n, 1)),
        np.full((n, 3), 0.1),
        np.zeros((n, 3)),
        np.zeros(n),
        -np.ones(n, np.int8),
    )


def _with_extra(tmp_path: Path, extra: Interaction | None = None, raw=None) -> Path:
    path = tmp_path / 'ds.h5'
    its = make_interactions(3, seed=6)
    write_dataset(path, its + ([extra] if extra else []))
    if raw is not None:
        with h5py.File(path, 'a') as f:
            d = f['data'].create_dataset(str(len(its)), data=raw[0])
            for k, v in raw[1].items():
                d.attrs[k] = v
    return path


def test_windows_from_dataset_counts_what_it_leaves_out(tmp_path):
    path = _with_extra(tmp_path, Interaction('x', 'press', _free_motion(), 'bar', 'wood_board'))
    tw = windows_from_dataset(read_dataset(path))
    assert len(tw) == 24 and tw.n_entries == 25
    ((key, why),) = tw.skipped
    assert key == '24' and 'no contact window' in why
    assert tw.features.shape == (24, N_FEATURES)
    assert len(tw.tools) == len(tw.environments) == 24
    assert 'skipped' in tw.summary()


def test_several_windows_keep_the_longest(tmp_path):
    its = make_interactions(1, seed=8, skills=('press',))
    s = its[0].samples
    # Two contacts: the demonstration, then 0.5 s later a short bump.
    t2 = s.t[-1] + 0.02 + np.arange(50) / 50.0
    f2 = np.zeros((50, 3))
    f2[25:35, 2] = 5.0
    bump = Samples(
        t2,
        np.zeros((50, 3)),
        np.tile([0, 0, 0, 1.0], (50, 1)),
        f2,
        np.zeros((50, 3)),
        np.zeros(50),
        -np.ones(50, np.int8),
    )
    path = tmp_path / 'two.h5'
    write_dataset(path, [Interaction('0', 'press', Samples.concatenate([s, bump]))])
    tw = windows_from_dataset(read_dataset(path))
    assert tw.several == [('0', 2)] and len(tw) == 1
    assert tw.windows[0].duration > 1.0


def test_train_then_evaluate(dataset, tmp_path, capsys):
    model = tmp_path / 'model.npz'
    assert main(['train', str(dataset), '-o', str(model)]) == 0
    out = capsys.readouterr().out
    assert 'C = ' in out and 'wrote' in out
    m = SkillModel.load(model)
    assert (
        list(m.classes_) == list(SKILLS)
        and m.n_training_windows_ == 48
        and m.trained_on == 'small.h5'
    )

    figs = tmp_path / 'figs'
    assert (
        main(['evaluate', str(dataset), '--model', str(model), '--json', '--figures', str(figs)])
        == 0
    )
    r = json.loads(capsys.readouterr().out)
    cv = r['cross_validation']
    assert cv['folds'] == 5 and 0.0 <= cv['accuracy'] <= 1.0
    assert cv['accuracy'] > 0.8
    assert set(cv['precision']) == set(SKILLS) == set(cv['recall'])
    assert np.array(cv['confusion']).sum() == 48
    assert r['C'] == m.C_
    for key in ('leave_one_environment_out', 'leave_one_tool_out'):
        assert r[key]['n_groups'] >= 2 and r[key]['accuracy'] is not None
        assert np.array(r[key]['confusion']).sum() == 48  # every window held out once
    fam = r['leave_one_family_out']
    assert set(fam['values']) == {'wall', 'search'} and fam['n_plain'] == 24
    assert fam['values']['wall']['n'] == fam['values']['search']['n'] == 16  # 2 of 6 a skill
    assert fam['minimum'] == min(v['accuracy'] for v in fam['values'].values())
    assert fam['values'][fam['minimum_value']]['accuracy'] == fam['minimum']
    assert sum(map(sum, fam['values']['wall']['confusion'])) == 16
    style = r['leave_one_style_out']
    assert style['speed']['measure'] == 'median TCP speed [m/s]'  # no speed attribute
    for key in ('speed', 'duration_longest', 'duration_shortest'):
        assert style[key]['n'] == 16 and 0.0 <= style[key]['accuracy'] <= 1.0  # 2 of 6 a skill
    assert r['training_time']['n_windows'] == 48 and r['training_time']['best_s'] > 0
    lat = r['latency_per_window']
    assert 0 < lat['p50_s'] <= lat['p99_s']
    assert len(r['mutual_information']) == N_FEATURES
    assert [d['k'] for d in r['k_best']] == list(range(1, N_FEATURES + 1))
    assert r['given_model']['accuracy_on_dataset'] > 0.9
    for name in ('confusion.png', 'mutual_information.png', 'k_best.png'):
        assert (figs / name).stat().st_size > 1000

    assert main(['evaluate', str(dataset), '--no-k-best']) == 0
    text = capsys.readouterr().out
    assert '5-fold accuracy' in text and 'leave-one-environment-out' in text and 'p99' in text
    assert 'leave-one-style-out, the fastest third' in text
    assert 'leave-one-family-out' in text and 'minimum' in text and 'wall:' in text


def test_leave_one_family_out_trains_without_the_value_and_tests_with_it(dataset):
    """Each non-default family value is its own split (families overlap): the windows
    with it tested on a model trained on every window without it."""
    from kroco_ros.core.recognition import training as T

    tw = windows_from_dataset(read_dataset(dataset))
    assert tw.families.count('plain') == 24 and tw.families.count('wall+search') == 8
    y = T.labels(tw.skills)
    r = T.leave_one_family_out(tw.features, y, tw.families, C=100.0)
    for value in ('wall', 'search'):
        held = np.array([value in f.split('+') for f in tw.families])
        m = SkillModel(C=100.0).fit(
            tw.features[~held], [s for s, h in zip(tw.skills, held) if not h]
        )
        truth = np.array([s for s, h in zip(tw.skills, held) if h])
        assert r['values'][value]['n'] == len(truth) == 16
        right = np.mean(m.predict(tw.features[held]) == truth)
        assert r['values'][value]['accuracy'] == pytest.approx(right)
        assert set(r['values'][value]['support'].values()) == {2}


def test_entries_without_a_family_read_as_plain(tmp_path):
    """Datasets made before families (no `family` attribute) are all 'plain': there is
    nothing to hold out, and the report says so."""
    from kroco_ros.core.recognition import training as T

    path = tmp_path / 'old.h5'
    write_dataset(path, make_interactions(2, seed=7))
    ds = read_dataset(path)
    assert all('family' not in it.attrs and it.family == 'plain' for it in ds.interactions)
    tw = windows_from_dataset(ds)
    assert set(tw.families) == {'plain'} and len(tw.families) == len(tw)
    r = T.leave_one_family_out(tw.features, T.labels(tw.skills), tw.families, C=100.0)
    assert r['values'] == {} and r['minimum'] is None and r['n_plain'] == len(tw)


def test_leave_one_style_out_holds_out_the_fastest_third_of_each_skill(tmp_path):
    """With the entries' `speed` attribute, the fastest third of every skill is tested on a
    model trained on the slower two thirds."""
    from kroco_ros.core.recognition import training as T
    from kroco_ros.core.recognition.model import SkillModel

    its = make_interactions(6, seed=8)
    seen: dict[str, int] = {}
    for it in its:
        seen[it.skill] = seen.get(it.skill, -1) + 1
        it.attrs['speed'] = 0.5 + seen[it.skill] * 0.3  # 0.5 ... 2.0 within each skill
    write_dataset(tmp_path / 's.h5', its)
    tw = windows_from_dataset(read_dataset(tmp_path / 's.h5'))
    speeds, source = T.window_speeds(tw)
    assert source == 'entry attribute speed' and len(speeds) == 48
    r = T.leave_one_style_out(tw.features, T.labels(tw.skills), speeds, C=100.0)
    assert r['n'] == 16 and set(r['threshold'].values()) == {0.5 + 4 * 0.3}
    assert sum(map(sum, r['confusion'])) == 16
    # The same split by hand: train on the slower two thirds, test the fastest.
    fast = speeds >= 0.5 + 4 * 0.3 - 1e-9
    m = SkillModel(C=100.0).fit(tw.features[~fast], [s for s, f in zip(tw.skills, fast) if not f])
    truth = [s for s, f in zip(tw.skills, fast) if f]
    assert len(truth) == r['n'] == 16  # the same windows held out
    right = np.mean(m.predict(tw.features[fast]) == np.array(truth))
    assert r['accuracy'] == pytest.approx(right)


def _refused(argv, capsys, *needles):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1, err
    for n in needles:
        assert n in err, err
    return err


def test_bad_inputs_are_refused_in_one_line(dataset, tmp_path, capsys):
    out = str(tmp_path / 'm.npz')
    missing = str(tmp_path / 'nope.h5')
    _refused(['train', missing, '-o', out], capsys, missing, 'no such file')
    _refused(['evaluate', missing], capsys, missing)

    notes = tmp_path / 'notes.txt'
    notes.write_text('hello')
    _refused(['train', str(notes), '-o', out], capsys, str(notes), 'not an HDF5')

    empty = tmp_path / 'empty.h5'
    write_dataset(empty, [])
    _refused(['train', str(empty), '-o', out], capsys, str(empty), 'no usable')

    rows = make_interactions(1, seed=9, skills=('press',))[0].samples.to_kroco()
    (tmp_path / 'u').mkdir()
    unknown = _with_extra(
        tmp_path / 'u', raw=(rows, {'label_string': 'juggle', 'tool': 'bar', 'environment': 'x'})
    )
    _refused(['train', str(unknown), '-o', out], capsys, '/data/24', 'juggle', '--skip-bad')

    nan_rows = rows.copy()
    nan_rows[5:8, 7] = np.nan
    (tmp_path / 'n').mkdir()
    nan = _with_extra(tmp_path / 'n', raw=(nan_rows, {'label': 1, 'label_string': 'press'}))
    _refused(['evaluate', str(nan)], capsys, '/data/24', 'NaN')

    (tmp_path / 's').mkdir()
    short = _with_extra(tmp_path / 's', Interaction('x', 'touch', _free_motion()))
    _refused(['train', str(short), '-o', out], capsys, '/data/24', 'no contact window')
    # ...and with --skip-bad the rest is used, the skipped entry named.
    assert main(['train', str(short), '-o', out, '--skip-bad']) == 0
    assert 'skipped' in capsys.readouterr().out and SkillModel.load(out).n_training_windows_ == 24

    bad_model = tmp_path / 'bad.npz'
    bad_model.write_bytes(b'garbage')
    _refused(['evaluate', str(dataset), '--model', str(bad_model)], capsys, str(bad_model))


@pytest.mark.slow
@pytest.mark.skipif(
    not SHIPPED.exists(), reason=f'the shipped dataset {SHIPPED.name} is not there yet'
)
def test_shipped_dataset_trains_a_good_model(tmp_path):
    tw = windows_from_dataset(read_dataset(SHIPPED))
    assert len(tw) >= 400 and set(tw.skills) == set(SKILLS)
    from kroco_ros.core.recognition.training import cross_validate, labels

    cv = cross_validate(tw.features, labels(tw.skills), C=100)
    assert cv['accuracy'] >= 0.9
