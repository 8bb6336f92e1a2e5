"""core.recognition.stream, with its join (join.py) and frames (frames.py): joining the
three sensor topics by stamp, in any interleaving, and bad input."""

import math

import numpy as np
import pytest

from kroco_ros.core.geometry import axis_angle_quat, quat_conj, rotate
from kroco_ros.core.recognition.frames import sensor_to_base
from kroco_ros.core.recognition.join import JoinParams
from kroco_ros.core.recognition.segmentation import SegmentationParams, segment_indices
from kroco_ros.core.recognition.stream import StreamSegmenter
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


def _wrench(fz, mz):
    """The profile's force and torque, N x 3 (along z)."""
    zero = np.zeros(len(fz))
    return np.c_[zero, zero, fz], np.c_[zero, zero, mz]


def _feed(seg, events, fz, mz):
    out = []
    for part, k in events:
        out += _feed_one(seg, part, k, fz, mz)
    return out + seg.flush()


def test_any_interleaving_of_ordered_topics_gives_the_offline_windows():
    t, fz, mz = _profile()
    n = len(t)
    force, torque = _wrench(fz, mz)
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
    events = [e for e in events if e != ('g', 200)]  # a lost gripper message: held
    seg = StreamSegmenter()
    windows = _feed(seg, events, fz, mz)
    text = '\n'.join(seg.warnings())
    assert 'NaN or infinite' in text
    assert 'is older than the last segmented sample' in text
    assert seg.samples == len(t) - 1 and seg.dropped == 2
    assert windows and all(np.isfinite(w.force).all() for w in windows)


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


def test_a_pose_lagging_seconds_behind_loses_nothing():
    # A replay at high rate can deliver one topic in bursts far behind the others; as long
    # as nothing is lost, every sample must still be joined (no time-out on stamps).
    t, fz, mz = _profile()
    n = len(t)
    lag = 1000  # samples: the pose topic arrives 2 s of stamps late
    events = []
    for k in range(n + lag):
        if k < n:
            events += [('w', k), ('g', k)]
        if k >= lag:
            events.append(('p', k - lag))
    seg = StreamSegmenter()
    windows = _feed(seg, events, fz, mz)
    assert seg.warnings() == [] and seg.samples == n
    assert len(windows) == 3


def test_a_lost_pose_is_interpolated_across():
    t, fz, mz = _profile(1.0)
    events = [(p, k) for k in range(len(t)) for p in 'wpg' if (p, k) != ('p', 100)]
    seg = StreamSegmenter()
    out = []
    for part, k in events:
        out += _feed_one(seg, part, k, fz, mz)
    assert seg.samples == len(t) and seg.warnings() == []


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


# Real-arm timing (issue 13): the wrench drives the clock, the pose runs at its own rate
# and stamps, the gripper comes rarely or not at all.


def _yaw(a):
    return tuple(axis_angle_quat((0.0, 0.0, 1.0), a))


def _real_arm_events(n, pose_every=2, pose_offset_ns=700_000, grip_every=25, lag=3):
    """(arrival order) events of a stream whose pose runs at 1/pose_every of the wrench
    rate with stamps offset by pose_offset_ns, and whose gripper runs at 1/grip_every;
    each pose arrives `lag` wrench samples late."""
    events = []
    for k in range(n + lag + pose_every):
        if k < n:
            events.append(('w', k, T0 + round(k * 1e9 / RATE)))
            if k % grip_every == 0:
                events.append(('g', k, T0 + round(k * 1e9 / RATE) - 300_000))
        j = k - lag
        if j >= 0 and j % pose_every == 0 and j < n + pose_every:
            events.append(('p', j, T0 + round(j * 1e9 / RATE) + pose_offset_ns))
    return events


def _feed_real(seg, events, fz, mz, speed=0.05):
    out = []
    for part, _k, ns in events:
        s = (ns - T0) * 1e-9
        if part == 'w':
            k = round(s * RATE)
            out += seg.add_wrench(ns, (0.0, 0.0, fz[k]), (0.0, 0.0, mz[k]))
        elif part == 'p':
            out += seg.add_pose(ns, (speed * s, 0.0, 0.0), _yaw(0.5 * s))
        else:
            out += seg.add_gripper(ns, 0.25, 1)
    return out + seg.flush()


def test_real_timing_gives_the_windows_of_the_exact_stamp_stream():
    t, fz, mz = _profile()
    n = len(t)
    exact = _feed(StreamSegmenter(), [(p, k) for k in range(n) for p in 'wpg'], fz, mz)
    seg = StreamSegmenter()
    real = _feed_real(seg, _real_arm_events(n), fz, mz)
    assert seg.warnings() == [] and seg.samples == n
    assert [(w.t[0], len(w)) for w in real] == [(w.t[0], len(w)) for w in exact]
    for w in real:
        s = w.t - T0 * 1e-9
        # linear motion and constant-rate yaw: interpolation gives them exactly
        np.testing.assert_allclose(w.position[:, 0], 0.05 * s, atol=1e-7)
        yaw = 2 * np.arctan2(w.orientation[:, 2], w.orientation[:, 3])
        np.testing.assert_allclose(yaw, 0.5 * s, atol=1e-6)
        assert (w.grasp_status == 1).all() and (w.gripper_width == np.float32(0.25)).all()


def test_the_gripper_is_held_from_its_newest_message_at_or_before_each_sample():
    seg = StreamSegmenter(SegmentationParams(min_samples=1, min_duration_s=0.0))
    ns = [T0 + k * 2_000_000 for k in range(200)]
    seg.add_gripper(ns[0], 0.0, -1)
    seg.add_gripper(ns[50] + 1, 0.5, 0)  # just after sample 50
    seg.add_gripper(ns[120], 0.8, 1)
    for k in range(200):
        seg.add_pose(ns[k], (0, 0, 0), (0, 0, 0, 1))
        seg.add_wrench(ns[k], (0, 0, 5.0), (0, 0, 0))
    (w,) = seg.flush()
    assert (w.grasp_status[:51] == -1).all() and (w.grasp_status[51:120] == 0).all()
    assert (w.grasp_status[120:] == 1).all()


def test_without_a_gripper_source_the_grasp_is_unknown():
    t, fz, mz = _profile()
    n = len(t)
    seg = StreamSegmenter(join=JoinParams(gripper=False))
    events = [(p, k) for k in range(n) for p in 'wp']
    windows = _feed(seg, events, fz, mz)
    assert len(windows) == 3 and seg.warnings() == []
    for w in windows:
        assert np.isnan(w.gripper_width).all() and (w.grasp_status == -2).all()


def test_sensor_frame_wrench_is_rotated_and_its_moment_moved_to_the_tcp():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(3)
    for _ in range(20):
        q_pose = Rotation.random(random_state=rng).as_quat()
        q_sensor = Rotation.random(random_state=rng).as_quat()
        p_sensor = rng.normal(size=3) * 0.1
        f, m = rng.normal(size=3) * 5, rng.normal(size=3)
        join = JoinParams(
            wrench_frame='sensor',
            sensor_position=tuple(p_sensor),
            sensor_orientation=tuple(q_sensor),
        )
        got_f, got_m = sensor_to_base(f, m, q_pose, join)
        R = (Rotation.from_quat(q_pose) * Rotation.from_quat(q_sensor)).as_matrix()
        r = Rotation.from_quat(q_pose).apply(p_sensor)
        np.testing.assert_allclose(got_f, R @ f, atol=1e-12)
        np.testing.assert_allclose(got_m, R @ m + np.cross(r, R @ f), atol=1e-12)
    flipped, _ = sensor_to_base(f, m, q_pose, JoinParams(wrench_sign=-1.0))
    np.testing.assert_allclose(flipped, -f)


def test_a_sensor_frame_stream_segments_as_the_base_frame_one():
    # The tool turns while in contact: a base-frame threshold seen through the sensor.
    t, fz, mz = _profile()
    n = len(t)
    base = _feed(StreamSegmenter(), [(p, k) for k in range(n) for p in 'wpg'], fz, mz)
    join = JoinParams(wrench_frame='sensor')
    seg = StreamSegmenter(join=join)
    out = []
    for k in range(n):
        ns = T0 + round(k * 1e9 / RATE)
        q = _yaw(0.5 * t[k])
        qi = quat_conj(q)
        out += seg.add_pose(ns, (0, 0, 0), q)
        out += seg.add_wrench(ns, rotate(qi, (fz[k], 0, 0)), rotate(qi, (0, 0, mz[k])))
        out += seg.add_gripper(ns, 0.0, -1)
    out += seg.flush()
    assert [(w.t[0], len(w)) for w in out] == [(w.t[0], len(w)) for w in base]
    np.testing.assert_allclose(out[0].force[:, 0], base[0].force[:, 2], atol=1e-9)


# Bad input to the join (issue 13 item 7): one warning kind each, bounded memory, and
# labelling resumes when good input returns.


def _stream(seg, n, skip=lambda part, k: False, frame=lambda k: 'base', offset=0):
    out = []
    for k in range(offset, offset + n):
        ns = T0 + round(k * 1e9 / RATE)
        fz = 4.0 if (k // 250) % 2 else 0.0  # 0.5 s on, 0.5 s off
        if not skip('w', k):
            out += seg.add_wrench(ns, (0, 0, fz), (0, 0, 0), frame_id=frame(k))
        if not skip('p', k):
            out += seg.add_pose(ns, (0, 0, 0), (0, 0, 0, 1))
        if not skip('g', k):
            out += seg.add_gripper(ns, 0.0, -1)
    return out


def test_a_pose_that_stops_keeps_memory_bounded_and_labelling_resumes():
    seg = StreamSegmenter(max_pending=400)
    out = _stream(seg, 5000, skip=lambda part, k: part == 'p' and 1000 <= k < 4000)
    assert len(seg.topics.wrench) <= 400 and len(seg.topics.pose_t) <= 400
    out += seg.flush()
    kinds = [k for k, _ in seg.keyed_warnings()]
    assert kinds == ['pose']
    late = [w for w in out if w.t[0] > (T0 + 4000 * 2_000_000) * 1e-9]
    assert len(late) == 2  # the contacts at samples 4250-4500 and 4750-5000: resumed
    assert 5000 - 3000 <= seg.samples < 5000 - 3000 + 400


def test_a_gripper_that_never_publishes_warns_once_and_labels_go_on():
    seg = StreamSegmenter()
    out = _stream(seg, 3000, skip=lambda part, k: part == 'g')
    out += seg.flush()
    warnings = seg.keyed_warnings()
    assert [k for k, _ in warnings] == ['gripper']
    assert 'grasp UNKNOWN' in warnings[0][1]
    assert len(out) == 6 and all((w.grasp_status == -2).all() for w in out)


def test_a_gripper_that_stops_and_returns():
    seg = StreamSegmenter()
    out = _stream(seg, 3000, skip=lambda part, k: part == 'g' and 600 <= k < 1800)
    out += seg.flush()
    assert [k for k, _ in seg.keyed_warnings()] == ['gripper']
    assert (out[-1].grasp_status == -1).all()  # back once it returned


def test_a_wrench_frame_that_changes_mid_stream_warns_once():
    seg = StreamSegmenter()
    out = _stream(seg, 3000, frame=lambda k: 'base' if k < 1500 else 'tool0')
    out += seg.flush()
    warnings = seg.keyed_warnings()
    assert [k for k, _ in warnings] == ['frame']
    assert "'base' to 'tool0'" in warnings[0][1]
    assert len(out) == 6


def test_messages_out_of_order_within_the_tolerance_are_reordered():
    t, fz, mz = _profile()
    n = len(t)
    exact = _feed(StreamSegmenter(), [(p, k) for k in range(n) for p in 'wpg'], fz, mz)
    events = _real_arm_events(n, pose_every=4, lag=6)
    # swap neighbouring messages of each topic now and then
    rng = np.random.default_rng(1)
    for i in rng.choice(len(events) - 8, 150, replace=False):
        j = next(j for j in range(i + 1, len(events)) if events[j][0] == events[i][0])
        events[i], events[j] = events[j], events[i]
    seg = StreamSegmenter()
    real = _feed_real(seg, events, fz, mz)
    kinds = {k for k, _ in seg.keyed_warnings()}
    assert 'reorder' in kinds and kinds <= {'reorder', 'order'}
    assert seg.samples >= n - 5
    assert [round((w.t[0] - T0 * 1e-9) * RATE) for w in real] == [
        round((w.t[0] - T0 * 1e-9) * RATE) for w in exact
    ]


def test_segment_takes_samples_and_an_optional_wrench_in_their_place():
    from types import SimpleNamespace

    from kroco_ros.core.samples import Samples

    t, fz, mz = _profile()
    n = len(t)
    force, torque = _wrench(fz, mz)
    expected = segment_indices(T0 * 1e-9 + t, force, torque, SegmentationParams())
    # One-sample records, as the simulator's Sample, become Samples in their order.
    records = [
        SimpleNamespace(
            t=T0 * 1e-9 + t[k],
            position=(0.01 * k / n, 0.0, 0.0),
            orientation=(0.0, 0.0, 0.0, 1.0),
            force=force[k],
            torque=torque[k],
            gripper_width=0.25,
            grasp_status=1,
        )
        for k in range(n)
    ]
    samples = Samples.of(records)
    assert samples.grasp_status.dtype == np.int8 and samples.position.shape == (n, 3)
    got = StreamSegmenter(epoch_ns=T0).segment(samples)
    assert len(got) == len(expected) == 3
    for w, (a, b) in zip(got, expected):
        assert len(w) == b - a and w.t[0] == pytest.approx(t[a], abs=1e-6)
    # The wrench given stands in for the samples' own: no force, no contact window.
    assert StreamSegmenter().segment(samples, np.zeros((n, 3)), np.zeros((n, 3))) == []
