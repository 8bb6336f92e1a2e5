"""Sizes a sender controls are bounded, and a refusal never carries the payload back
(issue 20 item 5): skill strings, window order, the segmenter's longest window."""

from __future__ import annotations

import time

import numpy as np
import pytest

from kroco_ros.core.recognition.classifier import BadWindow, SkillClassifier
from kroco_ros.core.recognition.corrections import CorrectionStore
from kroco_ros.core.recognition.segmentation import WINDOW_SAMPLES_CAP, SegmentationParams
from kroco_ros.core.skills import UnknownSkillError, skill_id
from support.windows import press_slide_model, receipts, synthetic_window


@pytest.fixture
def classifier(tmp_path):
    model = press_slide_model(np.random.default_rng(0), 6, trained_on='test')
    store = CorrectionStore(tmp_path / 'c.sqlite')
    warnings: list[str] = []
    c = SkillClassifier(model, store, retrain=False, warn=lambda k, t: warnings.append(t))
    yield c, warnings
    c.close()
    store.close()


def test_a_huge_skill_string_is_refused_at_once_and_never_echoed(classifier):
    c, warnings = classifier
    c.label(synthetic_window('press', np.random.default_rng(1)), 1)
    huge = 'x' * 100_000_000
    t0 = time.process_time()
    (r,) = receipts(c, [(1, huge, 5)])
    cpu = time.process_time() - t0
    assert not r.stored and 'unknown skill' in r.reason
    assert len(r.skill) < 100 and len(r.reason) < 300 and '100000000 characters' in r.skill
    assert all(len(w) < 300 for w in warnings)
    assert cpu < 2.0  # a bound on the work, not a timing: the whole string is never copied
    with pytest.raises(UnknownSkillError) as e:
        skill_id(' ' * 1000 + 'press')
    assert len(str(e.value)) < 300


def test_a_window_whose_times_go_backwards_is_refused(classifier):
    c, _ = classifier
    w = synthetic_window('press', np.random.default_rng(2))
    t = w.t.copy()
    t[40], t[41] = t[41], t[40]
    import dataclasses

    with pytest.raises(BadWindow) as e:
        c.label(dataclasses.replace(w, t=t), 3)
    assert e.value.kind == 'order' and 'sample 41' in str(e.value)
    t = w.t.copy()
    t[10] = t[9]  # a repeated stamp is no later either
    with pytest.raises(BadWindow, match='not increasing'):
        c.label(dataclasses.replace(w, t=t), 4)
    assert c.label(w, 5).skill in ('press', 'press_and_slide')  # the good one still is


def test_the_longest_window_parameter_is_bounded():
    SegmentationParams(max_window_samples=WINDOW_SAMPLES_CAP)
    with pytest.raises(ValueError, match=f'from 2 to {WINDOW_SAMPLES_CAP}'):
        SegmentationParams(max_window_samples=WINDOW_SAMPLES_CAP + 1)
