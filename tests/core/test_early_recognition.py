"""Early recognition's core (issue 22): the segmenter gives an open window's samples at a
steady cadence of sample time, in parts that add up to the closed window; the classifier
side puts the parts together; a prefix model, kept in the model file, labels the window
so far with how far into a typical window of its skill it is."""

from __future__ import annotations

import numpy as np
import pytest

from kroco_ros.core.recognition.model import SkillModel
from kroco_ros.core.recognition.model_file import ModelError
from kroco_ros.core.recognition.open_windows import OpenWindows
from kroco_ros.core.recognition.prefix import prefix, prefixes
from kroco_ros.core.recognition.segmentation import OnlineSegmenter, SegmentationParams
from kroco_ros.core.samples import SAMPLE_FIELDS
from support.windows import press_slide_model, synthetic_window


def _stream(seg, w, free_after=0.5, rate=200.0):
    """Push window `w` and `free_after` s of free motion; (updates, closed windows)."""
    updates, closed = [], []
    n_free = int(free_after * rate)
    t = np.concatenate([w.t, w.t[-1] + np.arange(1, n_free + 1) / rate])
    for k in range(len(t)):
        i = min(k, len(w) - 1)
        f = w.force[i] if k < len(w) else np.zeros(3)
        m = w.torque[i] if k < len(w) else np.zeros(3)
        out = seg.push(t[k], w.position[i], w.orientation[i], f, m, 0.0, -1)
        u = seg.open_update()
        if u is not None:
            updates.append((t[k], u))
        if out is not None:
            closed.append(out)
    return updates, closed


def test_the_open_windows_parts_add_up_to_the_closed_window():
    w = synthetic_window('press', np.random.default_rng(1), dur=1.6)
    updates, (closed,) = _stream(OnlineSegmenter(SegmentationParams(open_update_s=0.25)), w)
    assert len(updates) >= 5
    starts = {u[0] for _, u in updates}
    assert starts == {closed.t[0]}  # every part names the window's start
    # Consecutive, gapless, each at least 0.25 s of sample time after the one before ...
    firsts = [u[1] for _, u in updates]
    sizes = [len(u[2]) for _, u in updates]
    assert firsts == list(np.cumsum([0, *sizes[:-1]]))
    at = [t for t, _ in updates]
    assert at[0] - closed.t[0] >= 0.25 and min(np.diff(at)) >= 0.25 - 1e-9
    # ... and together the closed window's first samples, to the bit.
    joined = OpenWindows()
    for _, (_, first, part) in updates:
        so_far = joined.update(7, first, part)
    n = len(so_far)
    for f in SAMPLE_FIELDS:
        assert np.array_equal(getattr(so_far, f), getattr(closed, f)[:n]), f


def test_no_updates_when_off_or_for_a_contact_too_short_to_be_a_window():
    w = synthetic_window('press', np.random.default_rng(2), dur=1.0)
    updates, closed = _stream(OnlineSegmenter(SegmentationParams(open_update_s=0.0)), w)
    assert not updates and len(closed) == 1
    blip = w.slice(0, 8)  # 40 ms: under min_duration_s, never published
    seg = OnlineSegmenter(SegmentationParams(open_update_s=0.01, min_duration_s=0.05))
    updates, closed = _stream(seg, blip)
    assert not updates and not closed


def test_a_lost_update_is_counted_and_the_window_waits_for_its_close():
    w = synthetic_window('press', np.random.default_rng(3))
    held = OpenWindows()
    assert len(held.update(1, 0, w.slice(0, 50))) == 50
    assert held.update(1, 80, w.slice(80, 100)) is None and held.gaps == 1
    assert held.update(1, 100, w.slice(100, 120)) is None and held.gaps == 2
    assert len(held.update(2, 0, w.slice(0, 10))) == 10 and len(held) == 1
    held.close(2)
    assert len(held) == 0


def test_a_prefix_model_labels_a_window_so_far_and_says_how_far_it_is(tmp_path):
    rng = np.random.default_rng(4)
    model = press_slide_model(rng, 12, prefixes=True)
    assert model.label_prefix(synthetic_window('press', rng)) is None  # not fitted yet
    assert model.prefix_model() is not None
    slide = synthetic_window('press_and_slide', rng, dur=1.5)
    progress = []
    for s in (0.5, 1.0, 1.5):
        label, skills, how_far = model.label_prefix(prefix(slide, s))
        assert skills == ['press', 'press_and_slide'] and 0 <= label.confidence <= 1
        progress.append(how_far)
    assert progress == sorted(progress) and 0.2 < progress[0] < progress[-1] < 2.0
    assert label.skill == 'press_and_slide'
    # Kept in the model file, and by a retraining (with the model fitted on them).
    path = model.save(tmp_path / 'm.npz')
    again = SkillModel.load(path)
    assert again.prefixes_.typical_duration_s == model.prefixes_.typical_duration_s
    assert np.array_equal(again.prefixes_.features, model.prefixes_.features)
    retrained = model.retrained(model.training_features_[:2], ['press', 'press'])
    assert retrained.prefixes_.fitted is model.prefixes_.fitted


def test_prefixes_are_cut_at_fractions_and_seconds():
    w = synthetic_window('press', np.random.default_rng(5), dur=1.2)
    got = sorted(round(p.duration, 2) for p in prefixes(w))
    # 25, 50, 75 % of its 1.195 s and 0.25, 0.5, 1.0 s (each within two 5 ms samples).
    assert got == pytest.approx([0.25, 0.3, 0.5, 0.6, 0.9, 1.0], abs=0.011)


def test_a_model_file_with_prefix_features_and_no_skills_is_refused(tmp_path):
    import json

    model = press_slide_model(np.random.default_rng(6), 4, prefixes=True)
    path = model.save(tmp_path / 'm.npz')
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    del arrays['prefix_skills']
    np.savez(tmp_path / 'bad.npz', **arrays)
    with pytest.raises(ModelError, match='prefix features without their skills'):
        SkillModel.load(tmp_path / 'bad.npz')
    assert json.loads(str(arrays['metadata']))['typical_duration_s']
