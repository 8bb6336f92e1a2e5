"""core.stream: joining the three sensor topics by stamp, in any interleaving, and bad input."""

import math

import numpy as np

from kroco_ros.core.segmentation import SegmentationParams, segment_indices
from kroco_ros.core.stream import StreamSegmenter
from kroco_ros.nodes.warn import WarningLimiter

RATE = 500.0
T0 = 1_765_000_000 * 10**9


def _profile(seconds=4.0):
    t = np.arange(0, seconds, 1 / RATE)
    fz = np.zeros_like(t)
    for a, b in ((0.5, 1.2), (1.3, 1.6), (2.5, 3.1)):
        fz[(t >= a) & (t < b)] = 4.0
    mz = np.where((t >= 3.5) & (t < 3.8), 0.5, 0.0)  # a torque-only contact
    return t, fz, mz


def _feed(seg, events, fz, mz):
    out = []
    for part, k in events:
        out += _feed_one(seg, part, k, fz, mz)
    return out + seg.flush()


def test_any_interleaving_of_ordered_topics_gives_the_offline_windows():
    t, fz, mz = _profile()
    n = len(t)
    force = np.c_[np.zeros(n), np.zeros(n), fz]
    torque = np.c_[np.zeros(n), np.zeros(n), mz]
    expected = segment_indices(T0 * 1e-9 + t, force, torque, SegmentationParams())
    assert len(expected) == 3
    rng = np.random.default_rng(0)
    for trial in range(5):
        # Each topic in order, the three merged with random lags of up to 40 ms.
        lags = {p: rng.uniform(0, 0.04, n) for p in 'wpg'}
        events = sorted((k / RATE + lags[p][k], p, k) for p in 'wpg' for k in range(n))
        per_topic = {p: [k for _, q, k in events if q == p] for p in 'wpg'}
        events = [(p, k) for _, p, k in events]
        ordered = [sorted(v) == v for v in per_topic.values()]
        if not all(ordered):  # jitter reordered a topic: put each topic back in order
            its = {p: iter(sorted(per_topic[p])) for p in 'wpg'}
            events = [(p, next(its[p])) for p, _ in events]
        seg = StreamSegmenter()
        windows = _feed(seg, events, fz, mz)
        assert seg.warnings() == []
        got = [(round((w.t[0] - T0 * 1e-9) * RATE), len(w)) for w in windows]
        assert got == [(a, b - a) for a, b in expected], trial


def test_bad_parts_are_dropped_with_a_reason():
    t, fz, mz = _profile(1.5)
    fz = fz.copy()
    fz[300] = math.nan
    events = [(p, k) for k in range(len(t)) for p in 'wpg']
    events.insert(3 * 320, ('w', 250))  # a stamp from the past
    events = [e for e in events if e != ('g', 200)]  # a lost gripper message
    seg = StreamSegmenter()
    windows = _feed(seg, events, fz, mz)
    text = '\n'.join(seg.warnings())
    assert 'NaN or infinite' in text
    assert 'is older than the last complete sample' in text
    assert 'never got its gripper' in text
    assert 'never got its wrench' in text  # the NaN sample's other parts
    assert seg.samples == len(t) - 2 and seg.dropped == 4
    assert all(np.isfinite(w.force).all() for w in windows)


def test_warnings_are_rate_limited():
    logged = []
    logger = type('L', (), {'warning': lambda self, text: logged.append(text)})()
    lim = WarningLimiter(logger, period_s=60.0)
    for i in range(100):
        lim.warn('nan', f'bad sample {i}')
    lim.warn('other', 'something else')
    assert logged == ['bad sample 0', 'something else']
    assert lim.total == 101
    lim.period_s = 0.0
    lim.warn('nan', 'bad sample 100')
    assert logged[-1] == 'bad sample 100 (and 99 more like it)'


def test_a_topic_lagging_seconds_behind_loses_nothing():
    # A replay at high rate can deliver one topic in bursts far behind the others; as long
    # as nothing is lost, every sample must still be joined (no time-out on stamps).
    t, fz, mz = _profile()
    n = len(t)
    lag = 1000  # samples: the gripper topic arrives 2 s of stamps late
    events = []
    for k in range(n + lag):
        if k < n:
            events += [('w', k), ('p', k)]
        if k >= lag:
            events.append(('g', k - lag))
    seg = StreamSegmenter()
    windows = _feed(seg, events, fz, mz)
    assert seg.warnings() == [] and seg.samples == n
    assert len(windows) == 3


def test_a_lost_part_is_given_up_as_soon_as_its_topic_moves_on():
    t, fz, mz = _profile(1.0)
    events = [(p, k) for k in range(len(t)) for p in 'wpg' if (p, k) != ('p', 100)]
    seg = StreamSegmenter()
    out = []
    for part, k in events:
        out += _feed_one(seg, part, k, fz, mz)
        if (part, k) == ('p', 101):
            # the pose topic is past 100: sample 100 is given up, 101 can go on
            assert 'never got its pose' in ' '.join(seg.warnings())
    assert seg.samples == len(t) - 1


def _feed_one(seg, part, k, fz, mz):
    ns = T0 + round(k * 1e9 / RATE)
    if part == 'w':
        return seg.add_wrench(ns, (0.0, 0.0, fz[k]), (0.0, 0.0, mz[k]))
    if part == 'p':
        return seg.add_pose(ns, (k * 1e-4, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    return seg.add_gripper(ns, 0.0, -1)


def test_a_conditioner_sees_every_joined_sample_before_segmentation():
    t, fz, mz = _profile(1.5)
    events = [(p, k) for k in range(len(t)) for p in 'wpg']
    seen = []

    def halve(t_ns, force, torque, orientation):
        seen.append((t_ns, orientation.shape))
        return force * 0.25, torque  # 4 N -> 1 N: under the 2 N threshold

    seg = StreamSegmenter(conditioner=halve)
    assert _feed(seg, events, fz, mz) == []
    assert len(seen) == len(t) and seen[0] == (T0, (4,))
    assert len(_feed(StreamSegmenter(), events, fz, mz)) == 1
