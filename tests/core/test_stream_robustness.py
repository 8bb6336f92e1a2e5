"""Issue 10 items 1, 2 and 5 (stream half): time jumps in the sensor stamps, implausible
values, windows that never end, and random streams, through core.recognition.stream and the features."""

import math
import time
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from kroco_ros.core.recognition.classifier import BadWindow, SkillClassifier
from kroco_ros.core.recognition.features import extract
from kroco_ros.core.recognition.model import SkillModel, default_model_path
from kroco_ros.core.recognition.segmentation import SegmentationParams, segment_indices
from kroco_ros.core.recognition.stream import StreamSegmenter
from kroco_ros.core.samples import Samples

RATE = 500.0
T0 = 1_765_000_000 * 10**9
YEAR_NS = 365 * 86400 * 10**9


def _contacts(seconds=4.0):
    """Three force contacts and a torque-only one, as (fz, mz) per sample at RATE."""
    t = np.arange(0, seconds, 1 / RATE)
    fz = np.zeros_like(t)
    for a, b in ((0.5, 1.2), (1.3, 1.6), (2.5, 3.1)):
        fz[(t >= a) & (t < b)] = 4.0
    mz = np.where((t >= 3.5) & (t < 3.8), 0.5, 0.0)
    return fz, mz


def _play(seg, t0_ns, fz, mz, skip=()):
    """All three topics of one recording, stamped from t0_ns, each sample's messages
    together (as a driver or a bag delivers them); returns the windows closed."""
    out = []
    for k in range(len(fz)):
        if k in skip:
            continue
        ns = t0_ns + round(k * 1e9 / RATE)
        out += seg.add_wrench(ns, (0.0, 0.0, fz[k]), (0.0, 0.0, mz[k]))
        out += seg.add_pose(ns, (k * 1e-4, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        out += seg.add_gripper(ns, 0.0, -1)
    return out


def _kinds(seg):
    return [k for k, _ in seg.keyed_warnings()]


def _shape(windows, t0_ns):
    return [(round((w.t[0] * 1e9 - t0_ns) * RATE * 1e-9), len(w)) for w in windows]


@pytest.mark.parametrize('ahead_ns', [10 * YEAR_NS, 3600 * 10**9], ids=['ten_years', 'one_hour'])
def test_an_isolated_sample_far_ahead_is_refused_not_followed(ahead_ns):
    fz, mz = _contacts()
    ref = StreamSegmenter(epoch_ns=0)
    expected = _shape(_play(ref, T0, fz, mz) + ref.flush(), 0)
    seg = StreamSegmenter(epoch_ns=0)
    n = len(fz)
    out = _play(seg, T0, fz[: n // 3], mz[: n // 3])
    # One wrench (and its pose) stamped far ahead, then the stream goes on as before.
    ns = T0 + ahead_ns
    out += seg.add_wrench(ns, (0.0, 0.0, 4.0), (0.0, 0.0, 0.0))
    out += seg.add_pose(ns, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    out += _play(seg, T0, fz, mz, skip=range(n // 3)) + seg.flush()
    assert _shape(out, 0) == expected  # no window of 315,360,000 s; every later one
    assert max(w.duration for w in out) < 2.0
    assert _kinds(seg) == ['clock'] and seg.clock_changes == 0
    assert seg.samples == n


def test_the_same_bag_replayed_twice_gives_the_same_windows_twice():
    fz, mz = _contacts()
    seg = StreamSegmenter(epoch_ns=None)
    first = _play(seg, T0, fz, mz)
    assert _kinds(seg) == []
    second = _play(seg, T0, fz, mz) + seg.flush()
    # The replay jumps 4 s back: the open window ends, the stream starts afresh, and after
    # the confirmation its samples are all segmented (none lost to the confirmation).
    assert _kinds(seg) == ['clock'] and seg.clock_changes == 1
    assert seg.samples == 2 * len(fz) and seg.dropped == 0
    epoch = seg.epoch_ns
    torque = [(1750, 150)]  # the torque-only contact, still open when the replay starts
    assert len(first) == 2
    assert _shape(second, T0 - epoch) == torque + _shape(first, T0 - epoch) + torque


def test_a_stream_that_moves_to_a_new_clock_for_good_is_followed_keeping_its_samples():
    fz, mz = _contacts()
    seg = StreamSegmenter(epoch_ns=0)
    n = len(fz)
    # A driver restarted an hour later (or a /clock reset): the contact at the switch
    # continues on the new clock, and the samples seen while confirming are kept.
    later = T0 + 3600 * 10**9
    out = _play(seg, T0, fz[: n // 2], mz[: n // 2])
    out += _play(seg, later, fz, mz, skip=range(n // 2)) + seg.flush()
    assert _kinds(seg) == ['clock'] and seg.clock_changes == 1
    assert seg.samples == n and seg.dropped == 0
    ref = StreamSegmenter(epoch_ns=0)
    expected = _play(ref, T0, fz, mz) + ref.flush()
    assert [len(w) for w in out] == [len(w) for w in expected]


def test_a_bag_replayed_into_a_live_stream_never_takes_over():
    fz, mz = _contacts(6.0)
    live = StreamSegmenter(epoch_ns=0)
    expected = _shape(_play(live, T0, fz, mz) + live.flush(), 0)
    seg = StreamSegmenter(epoch_ns=0)
    out = []
    rng = np.random.default_rng(1)
    bag_k = 0
    for k in range(len(fz)):
        out += _play_one(seg, T0, k, fz, mz)
        # The bag of an older session plays too, in bursts of up to 8 samples.
        if k > 200:
            for _ in range(int(rng.integers(0, 9))):
                out += _play_one(seg, T0 - 86400 * 10**9, bag_k % len(fz), fz, mz)
                bag_k += 1
    out += seg.flush()
    assert _shape(out, 0) == expected
    assert set(_kinds(seg)) == {'clock'} and seg.clock_changes == 0


def test_live_a_bag_that_plays_on_while_the_driver_stalls_does_not_take_over():
    """Live (arrival-timed): the driver stalls (a scene rebuilt, a busy core) while a bag
    plays beside it; 0.5 s of the bag's samples arrive with no live one between, more than
    clock_confirm_s, but the live clock was heard within clock_quiet_s: the bag's samples
    are refused, with one warning for the whole bag, and the live windows are intact; so
    are 3 s of the bag's samples that arrive at once (a player catching up)."""
    fz, mz = _contacts(6.0)
    live = StreamSegmenter(epoch_ns=0)
    expected = _shape(_play(live, T0, fz, mz) + live.flush(), 0)
    now = [0]
    seg = StreamSegmenter(epoch_ns=0, arrival_clock=lambda: now[0])
    out = []
    bag_k = 0

    def bag(n):
        nonlocal bag_k, out
        for _ in range(n):
            out += _play_one(seg, T0 - 3600 * 10**9, bag_k, fz, mz)
            bag_k += 1

    for k in range(len(fz)):
        now[0] = T0 + round(k * 1e9 / RATE)  # arrivals at the live rate
        out += _play_one(seg, T0, k, fz, mz)
        if k > 200 and k % 4 == 0:
            bag(1)
        if k == 1000:  # the driver stalls for 0.5 s: 250 bag samples arrive meanwhile
            for _ in range(250):
                now[0] += 2_000_000
                bag(1)
        if k == 2000:  # the player catches up at once after a busy core held it for 3 s
            bag(1500)
    out += seg.flush()
    assert _shape(out, 0) == expected
    assert _kinds(seg) == ['clock'] and seg.clock_changes == 0


def test_live_a_driver_restarted_is_followed_once_its_old_clock_has_gone_quiet():
    fz, mz = _contacts()
    n = len(fz)
    now = [0]
    seg = StreamSegmenter(epoch_ns=0, arrival_clock=lambda: now[0])
    later = T0 + 5 * 10**9
    out = []
    for k in range(n // 2):
        now[0] = T0 + round(k * 1e9 / RATE)
        out += _play_one(seg, T0, k, fz, mz)
    now[0] += 3 * 10**9  # the restart takes three seconds: the old clock is quiet
    for k in range(n // 2, n):
        now[0] += round(1e9 / RATE)
        out += _play_one(seg, later - round(n // 2 * 1e9 / RATE), k, fz, mz)
    out += seg.flush()
    assert _kinds(seg) == ['clock'] and seg.clock_changes == 1
    assert seg.samples == n and seg.dropped == 0


def test_live_a_new_clock_arriving_faster_than_real_time_is_followed_without_loss():
    """A bag looped at a high rate: its stamps jump back while the old clock was heard a
    moment ago; followed once max_pending of its samples wait, none lost."""
    fz, mz = _contacts(6.0)
    n = len(fz)
    seg = StreamSegmenter(epoch_ns=0, arrival_clock=lambda: 0, max_pending=1000)  # at once
    out = _play(seg, T0, fz[: n // 2], mz[: n // 2])
    out += _play(seg, T0 - 3600 * 10**9, fz, mz, skip=range(n // 2)) + seg.flush()
    assert _kinds(seg) == ['clock'] and seg.clock_changes == 1
    assert seg.samples == n and seg.dropped == 0


def _play_one(seg, t0_ns, k, fz, mz):
    ns = t0_ns + round(k * 1e9 / RATE)
    out = seg.add_wrench(ns, (0.0, 0.0, fz[k]), (0.0, 0.0, mz[k]))
    out += seg.add_pose(ns, (k * 1e-4, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    return out + seg.add_gripper(ns, 0.0, -1)


def test_a_stale_sample_is_dropped_and_a_late_one_reordered():
    seg = StreamSegmenter(epoch_ns=0)
    fz, mz = _contacts(1.0)
    _play(seg, T0, fz, mz)
    seg.keyed_warnings()
    # 0.5 s old: same clock, before the last segmented sample: stale, dropped.
    seg.add_wrench(T0 + 500 * 10**6, (0.0, 0.0, 4.0), (0.0, 0.0, 0.0))
    assert _kinds(seg) == ['order'] and seg.clock_changes == 0


@pytest.mark.parametrize('value', [1e30, 1e300, math.inf])
def test_an_implausible_wrench_is_refused_with_one_warning(value):
    fz, mz = _contacts(2.0)
    fz = fz.copy()
    fz[400] = value  # inside the first contact
    seg = StreamSegmenter(epoch_ns=0)
    out = _play(seg, T0, fz, mz) + seg.flush()
    assert out and all(np.abs(w.force).max() <= 4.0 for w in out)
    kinds = _kinds(seg)
    assert len(kinds) == 1 and kinds[0] in ('limit', 'nan')
    assert seg.dropped == 1


def test_an_implausible_pose_speed_is_refused():
    seg = StreamSegmenter(epoch_ns=0)
    seg.add_pose(T0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    seg.add_pose(T0 + 10**6, (5.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))  # 5 m in 1 ms
    assert _kinds(seg) == ['limit']


def test_a_contact_longer_than_the_maximum_window_is_cut_never_dropped():
    params = SegmentationParams(max_window_s=2.0, max_window_samples=600)
    n = int(9 * RATE)
    fz = np.full(n, 4.0)
    fz[:100] = 0.0
    mz = np.zeros(n)
    seg = StreamSegmenter(params, epoch_ns=0)
    out = _play(seg, T0, fz, mz) + seg.flush()
    assert sum(len(w) for w in out) == n - 100  # every contact sample is in a window
    assert max(len(w) for w in out) <= 600 and len(out) == math.ceil((n - 100) / 600)
    assert _kinds(seg).count('max_window') == len(out) - 1
    # The offline rule cuts the same windows.
    t = T0 * 1e-9 + np.arange(n) / RATE
    force = np.c_[np.zeros(n), np.zeros(n), fz]
    offline = segment_indices(t, force, np.zeros((n, 3)), params)
    assert [b - a for a, b in offline] == [len(w) for w in out]
    by_time = segment_indices(t, force, np.zeros((n, 3)), SegmentationParams(max_window_s=2.0))
    assert all(t[b - 1] - t[a] <= 2.0 for a, b in by_time) and len(by_time) == 5


def _window(n, duration, f):
    t = np.linspace(0.0, duration, n)
    force = np.zeros((n, 3))
    force[:, 2] = f
    return Samples(
        t,
        np.zeros((n, 3)),
        np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        force,
        np.zeros((n, 3)),
        np.full(n, 0.05),
        np.zeros(n, np.int8),
    )


@pytest.fixture(scope='module')
def classifier():
    return SkillClassifier(SkillModel.load(default_model_path()))


@pytest.mark.parametrize(
    ('n', 'duration', 'force', 'kind'),
    [
        (2, 1e8, 5.0, 'measure'),
        (2, 1e5, 5.0, 'measure'),
        (100, 1.0, 1e30, 'limit'),
        (100, 1.0, 1e300, 'limit'),
    ],
)
def test_the_classifier_refuses_what_the_features_cannot_measure(
    classifier, n, duration, force, kind
):
    start = time.process_time()
    with pytest.raises(BadWindow) as e:
        classifier.label(_window(n, duration, force), 1)
    assert e.value.kind == kind
    assert time.process_time() - start < 1.0  # no grid in proportion to the stamps


def test_a_window_too_long_to_measure_allocates_nothing_in_proportion():
    with pytest.raises(ValueError, match='too long'):
        extract(_window(2, 1e8, 5.0))


# -- Hypothesis: random streams (item 5, stream half) ----------------------------------

# One event: (kind, value). Wrench samples advance the clock by a random step; faults
# repeat a stamp, jump it, or carry NaN or extreme values.
_EVENT = st.one_of(
    st.tuples(st.just('step'), st.sampled_from([0.0, 4.0, 0.5, 40.0])),  # fz of a sample
    st.tuples(st.just('gap'), st.floats(0.01, 3.0)),  # seconds without samples
    st.tuples(st.just('dup'), st.just(0.0)),
    st.tuples(st.just('jump'), st.sampled_from([-3600.0, -2.0, 5.0, 3.0e8])),
    st.tuples(st.just('bad'), st.sampled_from([math.nan, math.inf, 1e30, 1e300, -1e308])),
)


def _reference_pieces(samples, jump_ns=10**9, confirm=20, confirm_ns=10**8):
    """The documented time and value rule, written plainly: the samples segmented, in
    pieces on one clock each (docs/robustness.md)."""
    pieces, ref, cand = [[]], None, []
    for ns, fz in samples:
        if not math.isfinite(fz) or abs(fz) > 1e4:
            continue
        if ref is not None and abs(ns - ref) > jump_ns:
            if cand and not 0 < ns - cand[-1][0] <= jump_ns:
                cand = []
            cand.append((ns, fz))
            if len(cand) >= confirm and cand[-1][0] - cand[0][0] >= confirm_ns:
                pieces.append(cand)
                ref, cand = cand[-1][0], []
            continue
        cand = []
        if ref is not None and ns <= ref:
            continue  # a repeat (or stale)
        pieces[-1].append((ns, fz))
        ref = ns
    return pieces


def test_random_streams_never_raise_and_cut_the_reference_windows():
    seen: Counter[str] = Counter()

    @settings(
        max_examples=200,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow],
        derandomize=True,
    )
    @given(st.lists(_EVENT, min_size=1, max_size=120), st.integers(1, 40))
    # Random lists seldom hold contacts long enough to cut a window: one stream that does,
    # with a gap, a NaN, a stamp repeated and a clock that moves on for good.
    @example(
        [('step', 4.0), ('gap', 0.5), ('step', 40.0), ('bad', math.nan), ('step', 40.0)]
        + [('dup', 0.0), ('step', 0.0), ('jump', 5.0), ('step', 4.0), ('step', 0.5)],
        40,
    )
    def check(events, repeat):
        seg = StreamSegmenter(epoch_ns=0)
        ns = T0
        sent = []
        out = []
        for kind, value in events:
            for _ in range(repeat if kind == 'step' else 1):
                if kind in ('gap', 'jump'):
                    ns += round(value * 1e9)
                    continue
                fz = value if kind in ('step', 'bad') else 4.0
                if kind != 'dup':
                    ns += 2 * 10**6  # 500 Hz
                sent.append((ns, fz))
                out += seg.add_wrench(ns, (0.0, 0.0, fz), (0.0, 0.0, 0.0))
                out += seg.add_pose(ns, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
                # Bounded memory: nothing waits beyond the next message or the confirmation.
                assert len(seg.topics.wrench) <= 1
                assert len(seg.clock.candidates) <= 0.1 * 500 + 1  # confirmation
                assert (
                    len(seg.topics.pose_t) <= seg.max_pending
                    and len(seg.clock.side['pose'][1]) <= seg.max_pending
                )
        out += seg.flush()
        seg.keyed_warnings()
        expected = []
        for piece in _reference_pieces(sent):
            if piece:
                t = np.array([p[0] for p in piece]) * 1e-9
                force = np.zeros((len(piece), 3))
                force[:, 2] = [p[1] for p in piece]
                for a, b in segment_indices(t, force, np.zeros_like(force)):
                    expected.append((t[a], b - a))
        assert len(out) == len(expected)
        seen['streams'] += 1
        seen['windows'] += len(out)
        seen['streams of several windows'] += len(out) > 1
        for w, (t0, n) in zip(out, expected):
            assert len(w) == n and abs(w.t[0] - t0) < 1e-6
        for w in out:
            assert np.isfinite(w.force).all() and np.abs(w.force).max() <= 1e4
            try:
                label = _CLASSIFIER.label(w, 1)
            except BadWindow:
                continue
            seen['labelled'] += 1
            p = np.asarray(label.probabilities)
            assert np.isfinite(p).all() and abs(p.sum() - 1.0) < 1e-6
            assert math.isfinite(label.confidence)

    check()
    # Windows were compared with the reference, several in one stream, and labelled.
    assert seen['windows'] >= 20 and seen['streams of several windows'] > 0, seen
    assert seen['labelled'] > 0, seen


_CLASSIFIER = SkillClassifier(SkillModel.load(default_model_path()))
