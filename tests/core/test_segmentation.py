"""The online segmenter cuts exactly the windows the offline one cuts, on the same stream."""

from __future__ import annotations

import numpy as np
import pytest

from kroco_ros.core.recognition.segmentation import (
    OnlineSegmenter,
    SegmentationParams,
    segment,
    segment_indices,
)
from kroco_ros.core.samples import Samples

P = SegmentationParams()


def _stream(
    t: np.ndarray, force_norm: np.ndarray, torque_norm: np.ndarray, rng: np.random.Generator
) -> Samples:
    n = len(t)
    d_f = rng.normal(size=(n, 3))
    d_f /= np.linalg.norm(d_f, axis=1, keepdims=True)
    d_m = rng.normal(size=(n, 3))
    d_m /= np.linalg.norm(d_m, axis=1, keepdims=True)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return Samples(
        t,
        rng.normal(size=(n, 3)),
        q,
        d_f * force_norm[:, None],
        d_m * torque_norm[:, None],
        rng.uniform(0, 1, n),
        rng.integers(-1, 2, n).astype(np.int8),
    )


def _online(s: Samples, params: SegmentationParams = P) -> list[Samples]:
    seg = OnlineSegmenter(params)
    out = []
    for i in range(len(s)):
        w = seg.push(
            s.t[i],
            s.position[i],
            s.orientation[i],
            s.force[i],
            s.torque[i],
            s.gripper_width[i],
            s.grasp_status[i],
        )
        if w is not None:
            out.append(w)
    w = seg.flush()
    if w is not None:
        out.append(w)
    return out


def _assert_same(s: Samples, params: SegmentationParams = P) -> int:
    off = segment(s, params)
    on = _online(s, params)
    assert len(on) == len(off), (
        f'online {len(on)} windows, offline {len(off)}: '
        f'{[(w.t[0], w.t[-1]) for w in on]} vs '
        f'{[(w.t[0], w.t[-1]) for w in off]}'
    )
    for a, b in zip(on, off):
        np.testing.assert_array_equal(a.t, b.t)
        for f in ('position', 'orientation', 'force', 'torque', 'gripper_width', 'grasp_status'):
            np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0, atol=1e-12)
    return len(off)


def _runs(t: np.ndarray, intervals) -> np.ndarray:
    on = np.zeros(len(t), bool)
    for a, b in intervals:
        on |= (t >= a) & (t <= b)
    return on


@pytest.mark.parametrize('seed', range(12))
def test_random_streams_online_equals_offline(seed):
    rng = np.random.default_rng(seed)
    rate = rng.choice([50.0, 200.0, 1000.0])
    n = int(rate * rng.uniform(5, 15))
    # Jittered, strictly increasing times, with random dropouts (missing samples).
    t = np.cumsum(rng.uniform(0.5, 1.5, n) / rate)
    t = t[rng.uniform(size=n) > 0.1]
    # Contact runs separated by random gaps, many of them near 250 ms.
    edges, x = [], rng.uniform(0.1, 1.0)
    while x < t[-1]:
        dur = rng.uniform(0.0, 1.5)
        edges.append((x, x + dur))
        x += dur + rng.choice([rng.uniform(0.2, 0.3), rng.uniform(0.0, 1.0)])
    contact = _runs(t, edges)
    kind = rng.integers(0, 3, len(t))  # force only, torque only, both
    fn = np.where(contact & (kind != 1), rng.uniform(2.1, 20, len(t)), rng.uniform(0, 1.9, len(t)))
    mn = np.where(contact & (kind != 0), rng.uniform(0.31, 2, len(t)), rng.uniform(0, 0.29, len(t)))
    fn[contact & (kind == 1)] = rng.uniform(0, 1.9, int((contact & (kind == 1)).sum()))
    s = _stream(t, fn, mn, rng)
    assert _assert_same(s) >= 2  # windows compared, several (3-12 over these seeds)


@pytest.mark.parametrize('rate', [50.0, 1000.0])
@pytest.mark.parametrize('gap', [0.2499, 0.25, 0.2501, 0.26, 0.27, 0.24])
def test_gaps_around_250ms(rate, gap):
    rng = np.random.default_rng(int(gap * 1e4))
    t = np.arange(0, 3.0, 1 / rate)
    # Place the second contact so the free gap (last contact -> next contact) is `gap`.
    first_end = t[int(1.0 * rate)]
    second = t[t >= first_end + gap - 1e-12][0]
    contact = (t >= 0.5) & (t <= first_end) | (t >= second) & (t <= 2.5)
    s = _stream(t, np.where(contact, 8.0, 0.5), np.full(len(t), 0.05), rng)
    n = _assert_same(s)
    merged = (second - first_end) < P.gap_s
    assert n == (1 if merged else 2)


def test_next_contact_is_first_sample_past_the_gap():
    """At 50 Hz a free gap of 260 ms has its last free sample 240 ms after the contact:
    only the next contact sample itself shows that the gap was long enough."""
    rng = np.random.default_rng(1)
    t = np.round(np.arange(0, 3, 0.02), 10)
    contact = (t >= 0.5) & (t <= 1.0) | (t >= 1.26) & (t <= 2.0)
    s = _stream(t, np.where(contact, 5.0, 0.0), np.zeros(len(t)), rng)
    assert _assert_same(s) == 2


def test_dropout_inside_contact_is_not_a_gap():
    """Consecutive contact samples 400 ms apart (samples lost, none free) stay one window,
    offline and online alike."""
    rng = np.random.default_rng(2)
    t = np.arange(0, 3, 0.001)
    t = t[(t < 1.0) | (t > 1.4)]
    contact = (t >= 0.5) & (t <= 2.0)
    s = _stream(t, np.where(contact, 5.0, 0.0), np.zeros(len(t)), rng)
    assert _assert_same(s) == 1


def test_torque_only_contact():
    rng = np.random.default_rng(3)
    t = np.arange(0, 4, 0.001)
    contact = (t >= 1.0) & (t <= 2.0)
    s = _stream(t, np.full(len(t), 1.0), np.where(contact, 0.8, 0.1), rng)
    assert _assert_same(s) == 1
    ((a, b),) = segment_indices(s.t, s.force, s.torque, P)
    assert s.t[a] == pytest.approx(1.0, abs=2e-3) and s.t[b - 1] == pytest.approx(2.0, abs=2e-3)


def test_short_blips_are_dropped_both_ways():
    rng = np.random.default_rng(4)
    t = np.arange(0, 2, 0.001)
    contact = (t >= 0.5) & (t <= 0.52) | (t >= 1.0) & (t <= 1.6)
    s = _stream(t, np.where(contact, 5.0, 0.0), np.zeros(len(t)), rng)
    assert _assert_same(s) == 1


def test_stream_ending_in_contact():
    rng = np.random.default_rng(5)
    t = np.arange(0, 2, 0.02)
    s = _stream(t, np.where(t >= 1.0, 5.0, 0.0), np.zeros(len(t)), rng)
    assert _assert_same(s) == 1
