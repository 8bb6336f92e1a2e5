"""Hypothesis fuzz of what a teacher (or anything on the topics) can hand the classifier
(issue 20, item 7): store rows overwritten with anything, corrections with any window id
and skill string, windows with any values. Whatever comes, nothing raises but the
documented refusals, and what is whole goes on being used.

Derandomized with a fixed example count (as tests/core/test_stream_robustness.py): each
test asserts it saw both outcomes, which depends on the examples drawn."""

from __future__ import annotations

import io
import sqlite3
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kroco_ros.core.recognition.classifier import BadWindow, SkillClassifier
from kroco_ros.core.recognition.corrections import CorrectionStore
from kroco_ros.core.recognition.features import N_FEATURES, extract
from kroco_ros.core.samples import SAMPLE_FIELDS, Samples
from kroco_ros.core.skills import SKILLS
from support.windows import press_slide_model, synthetic_window

FUZZ = settings(
    max_examples=120,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return buf.getvalue()


def _cast(a: np.ndarray, dtype: str) -> np.ndarray:
    with np.errstate(invalid='ignore', over='ignore'):  # NaN to int: whatever it gives
        return a.astype(dtype)


_DTYPES = st.sampled_from(['float64', 'float32', 'int8', 'int64', 'U4', 'bool'])
_ARRAY = st.builds(
    lambda dtype, shape, fill: _npy(_cast(np.full(shape, fill), dtype)),
    _DTYPES,
    st.one_of(st.tuples(st.integers(0, 40)), st.tuples(st.integers(0, 6), st.integers(0, 17))),
    st.sampled_from([0.0, 1.5, np.nan, np.inf, -1e300, 7.0]),
)
_VALUE = st.one_of(
    _ARRAY,
    st.binary(max_size=64),
    st.text(max_size=40),
    st.sampled_from(list(SKILLS) + ['PRESS', 'press and slide', '', 'juggle']),
    st.integers(-(2**62), 2**62),
    st.floats(allow_nan=True),
)


@pytest.fixture(scope='module')
def store_template(tmp_path_factory):
    """A store of three corrections, copied for each example."""
    path = tmp_path_factory.mktemp('store') / 'c.sqlite'
    rng = np.random.default_rng(3)
    store = CorrectionStore(path)
    for i in (1, 2, 3):
        w = synthetic_window('press_and_slide', rng)
        store.add(w, extract(w), 'press_and_slide', window_id=i, predicted='press')
    store.close()
    return path.read_bytes()


def test_any_value_in_a_stored_row_is_used_or_reported_never_raised(store_template):
    seen = {'damaged': 0, 'whole': 0}

    @FUZZ
    @given(st.sampled_from(['features', 'samples', 'skill']), _VALUE)
    def check(column, value):
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / 'c.sqlite'
            path.write_bytes(store_template)
            db = sqlite3.connect(path)
            db.execute(f'UPDATE corrections SET {column}=? WHERE id=2', (value,))
            db.commit()
            db.close()
            store = CorrectionStore(path)
            try:
                Z, skills = store.training_set()
                kept = [c.id for c in store.corrections()]
                n = store.export(Path(d) / 'out.h5')
            finally:
                store.close()
            assert set(kept) | set(store.damaged) == {1, 2, 3}  # each used or reported
            assert {1, 3} <= set(kept) and len(skills) >= 2 and Z.shape == (len(skills), N_FEATURES)
            assert n == len(kept) and np.isfinite(Z).all()
            assert all(r == 2 for r in store.damaged)  # and only the row that was hit
            seen['damaged' if store.damaged else 'whole'] += 1

    check()
    assert seen['damaged'] > 10 and seen['whole'] > 0, seen


@pytest.fixture(scope='module')
def classifier(tmp_path_factory):
    model = press_slide_model(np.random.default_rng(0), 6, trained_on='test')
    store = CorrectionStore(tmp_path_factory.mktemp('c') / 'c.sqlite')
    c = SkillClassifier(model, store, retrain=False, warn=lambda k, t: None)
    rng = np.random.default_rng(4)
    for i in range(5):
        c.label(synthetic_window('press', rng), i)
    yield c
    c.close()
    store.close()


_SKILL_TEXT = st.one_of(
    st.sampled_from(list(SKILLS) + [' press ', 'Press-And-Slide', 'PRESSING', '\x00', '']),
    st.text(max_size=80),
    st.builds(lambda n: 'p' * n, st.integers(60, 300_000)),
)


def test_any_correction_gets_a_receipt_of_bounded_size(classifier):
    seen = {'stored': 0, 'refused': 0}

    @FUZZ
    @given(st.integers(-(2**63), 2**63 - 1), _SKILL_TEXT, st.integers(0, 2**63 - 1))
    def check(window_id, skill, stamp):
        r = classifier.correct(window_id, skill, stamp)
        assert len(r.skill) <= 100 and len(r.reason) <= 300
        known = 0 <= window_id < 5
        try:
            from kroco_ros.core.skills import skill_id

            valid = bool(skill.strip()) and bool(skill_id(skill))
        except ValueError:
            valid = False
        assert r.stored == (known and valid), (window_id, skill[:40], r.reason)
        seen['stored' if r.stored else 'refused'] += 1

    check()
    assert seen['stored'] > 0 and seen['refused'] > 0, seen


_ODD = st.sampled_from([np.nan, np.inf, -np.inf, 1e308, -3e4, 0.0, 1e-300])


def test_any_window_is_labelled_or_refused_as_a_bad_window(classifier):
    seen: dict[str, int] = {}
    rng = np.random.default_rng(5)
    base = synthetic_window('press_and_slide', rng, rate=200.0, dur=1.0)

    @FUZZ
    @given(
        st.lists(
            st.tuples(st.sampled_from(SAMPLE_FIELDS), st.integers(0, 10**6), _ODD), max_size=4
        ),
        st.integers(0, 200),
    )
    def check(changes, keep):
        fields = {f: np.array(getattr(base, f), copy=True) for f in SAMPLE_FIELDS}
        for f, at, value in changes:
            flat = fields[f].reshape(-1)
            if f != 'grasp_status':
                flat[at % len(flat)] = value
        s = Samples(*(fields[f][:keep] for f in SAMPLE_FIELDS))
        try:
            label = classifier.label(s, 10_000 + keep)
            assert label.skill in ('press', 'press_and_slide')
            assert np.isfinite(label.probabilities).all()
            kind = 'label'
        except BadWindow as e:
            kind, text = e.kind, str(e)
        else:
            text = ''
        assert '\n' not in text and len(text) < 300
        seen[kind] = seen.get(kind, 0) + 1

    check()
    assert seen.get('label', 0) > 0 and len(seen) >= 3, seen
