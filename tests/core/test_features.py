"""Table I features: names and order, physical meaning, frame invariance, rate independence."""

from __future__ import annotations

import numpy as np
import pytest

from kroco_ros.core.geometry import quat_mul, rotvec_to_matrix, rotvec_to_quat
from kroco_ros.core.recognition.features import (
    FEATURE_NAMES,
    N_FEATURES,
    FeatureExtractor,
    extract,
    extract_many,
)
from kroco_ros.core.recognition.segmentation import segment
from kroco_ros.core.samples import SAMPLE_FIELDS, Samples
from kroco_ros.core.skills import SKILLS
from support.synthetic_skills import make_interactions, random_demo

IDX = {n: i for i, n in enumerate(FEATURE_NAMES)}


def _window(demo, rate, rng, noise=True) -> Samples:
    return max(segment(demo.sample(rate, rng, noise=noise)), key=lambda s: s.duration)


def _const_window(t, p, f, m=None, rotvec=None) -> Samples:
    n = len(t)
    q = rotvec_to_quat(np.zeros((n, 3)) if rotvec is None else rotvec)
    return Samples(
        t, p, q, f, np.zeros((n, 3)) if m is None else m, np.zeros(n), np.zeros(n, np.int8)
    )


@pytest.fixture(scope='module')
def feature_range():
    """Spread of each feature over a small synthetic training set, to judge differences."""
    Z = extract_many(
        [max(segment(it.samples), key=lambda s: s.duration) for it in make_interactions(6, seed=11)]
    )
    return np.maximum(Z.max(axis=0) - Z.min(axis=0), 1e-9)


def test_thirty_named_features_in_table_order():
    assert len(FEATURE_NAMES) == N_FEATURES == 33
    assert len(set(FEATURE_NAMES)) == 33
    # Spot checks of Table I's numbering.
    assert IDX['duration'] == 0 and IDX['path_length_p'] == 1 and IDX['path_length_o'] == 2
    assert IDX['work_linear'] == 17 and IDX['zero_power_crossings'] == 21
    assert IDX['position_linearity'] == 24 and IDX['position_planarity'] == 25
    assert IDX['relative_wrench_variance_m'] == 29


def test_press_slide_turn_have_their_physics():
    t = np.arange(0, 2.0, 0.02)
    n = len(t)
    # A press held still: 15 N along -z, no motion.
    press = extract(_const_window(t, np.zeros((n, 3)), np.tile([0, 0, 15.0], (n, 1))))
    assert press[IDX['duration']] == pytest.approx(t[-1])
    assert press[IDX['path_length_p']] == pytest.approx(0.0, abs=1e-12)
    assert press[IDX['mean_abs_f']] == pytest.approx(15.0)
    assert press[IDX['normalized_sum_f']] == pytest.approx(15.0)
    assert press[IDX['work_linear']] == pytest.approx(0.0, abs=1e-12)
    assert press[IDX['zero_power_crossings']] == 0
    # A slide at 5 cm/s along x against 3 N of friction under 10 N of normal force.
    p = np.column_stack((0.05 * t, np.zeros(n), np.zeros(n)))
    f = np.tile([-3.0, 0.0, 10.0], (n, 1))
    slide = extract(_const_window(t, p, f))
    d = 0.05 * t[-1]
    assert slide[IDX['path_length_p']] == pytest.approx(d, rel=1e-9)
    assert slide[IDX['distance_p']] == pytest.approx(d, rel=1e-9)
    assert slide[IDX['path_length_ratio_p']] == pytest.approx(1.0)
    assert slide[IDX['mean_abs_v']] == pytest.approx(0.05, rel=1e-9)
    assert slide[IDX['work_linear']] == pytest.approx(-3.0 * d, rel=1e-9)  # friction takes energy
    assert slide[IDX['mean_power_linear']] == pytest.approx(-3.0 * 0.05, rel=1e-9)
    assert slide[IDX['position_linearity']] == pytest.approx(1.0)
    # A turn of 1 rad about z at constant rate against a 0.5 Nm moment.
    rv = np.column_stack((np.zeros(n), np.zeros(n), t / t[-1]))
    m = np.tile([0.0, 0.0, -0.5], (n, 1))
    turn = extract(_const_window(t, np.zeros((n, 3)), np.zeros((n, 3)), m, rv))
    assert turn[IDX['distance_o']] == pytest.approx(1.0, rel=1e-9)
    assert turn[IDX['path_length_o']] == pytest.approx(1.0, rel=1e-9)
    assert turn[IDX['mean_abs_w']] == pytest.approx(1.0 / t[-1], rel=1e-6)
    assert turn[IDX['work_angular']] == pytest.approx(-0.5, rel=1e-6)


def test_zero_power_crossings_count_reversals_not_noise():
    t = np.arange(0, 4.0, 0.02)
    n = len(t)
    rng = np.random.default_rng(0)
    # Back and forth along x (2 full periods) against friction, which always opposes the
    # motion: the power is negative throughout, the energy flow never reverses: 0.
    x = 0.02 * np.sin(2 * np.pi * 0.5 * t)
    v = np.gradient(x, t)
    f = np.column_stack((-4.0 * np.sign(v), np.zeros(n), np.full(n, 10.0)))
    assert extract(_const_window(t, np.column_stack((x, 0 * t, 0 * t)), f))[21] == 0
    # A constant push while the motion reverses 4 times: the power changes sign 4 times.
    f2 = np.tile([4.0, 0.0, 0.0], (n, 1))
    z = extract(_const_window(t, np.column_stack((x, 0 * t, 0 * t)), f2))
    assert z[21] == 4
    # A still press with noise on the force: no energy flow, no crossings.
    fn = np.tile([0, 0, 12.0], (n, 1)) + rng.normal(0, 0.1, (n, 3))
    pn = rng.normal(0, 1e-6, (n, 3))
    assert extract(_const_window(t, pn, fn))[21] == 0


def _rotate_shift(w: Samples, rotvec: np.ndarray, shift: np.ndarray) -> Samples:
    R = rotvec_to_matrix(rotvec)
    q = quat_mul(rotvec_to_quat(rotvec), w.orientation)
    return Samples(
        w.t,
        w.position @ R.T + shift,
        q,
        w.force @ R.T,
        w.torque @ R.T,
        w.gripper_width,
        w.grasp_status,
    )


@pytest.mark.parametrize('skill', SKILLS)
def test_invariant_to_rotating_and_shifting_the_base_frame(skill):
    rng = np.random.default_rng(SKILLS.index(skill))
    w = _window(random_demo(skill, rng), 50.0, rng)
    z = extract(w)
    for _ in range(3):
        z2 = extract(_rotate_shift(w, rng.normal(0, 2.0, 3), rng.uniform(-2, 2, 3)))
        np.testing.assert_allclose(z2, z, rtol=1e-6, atol=1e-9)


def test_quaternion_sign_does_not_matter():
    rng = np.random.default_rng(3)
    w = _window(random_demo('turn', rng), 1000.0, rng)
    flip = np.where(rng.uniform(size=len(w)) < 0.3, -1.0, 1.0)[:, None]
    w2 = Samples(
        w.t, w.position, w.orientation * flip, w.force, w.torque, w.gripper_width, w.grasp_status
    )
    np.testing.assert_allclose(extract(w2), extract(w), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize('skill', SKILLS)
def test_same_motion_at_50hz_and_1khz_gives_near_equal_features(skill, feature_range):
    rng = np.random.default_rng(100 + SKILLS.index(skill))
    for _ in range(3):
        demo = random_demo(skill, rng)
        z50 = extract(_window(demo, 50.0, rng, noise=False))
        z1k = extract(_window(demo, 1000.0, rng, noise=False))
        diff = np.abs(z50 - z1k) / feature_range
        worst = int(np.argmax(diff))
        assert diff.max() < 0.15, (
            f'{FEATURE_NAMES[worst]}: {z50[worst]} at 50 Hz, {z1k[worst]} at 1 kHz'
        )
        # With sensor noise the noise-driven details differ, the motion's measures do not.
        n50 = extract(_window(demo, 50.0, rng))
        n1k = extract(_window(demo, 1000.0, rng))
        for name in (
            'duration',
            'path_length_p',
            'path_length_o',
            'distance_p',
            'distance_o',
            'mean_abs_f',
            'mean_abs_m',
            'work_linear',
            'work_angular',
        ):
            i = IDX[name]
            assert abs(n50[i] - n1k[i]) / feature_range[i] < 0.05, name


def test_dropouts_inside_a_1khz_window():
    rng = np.random.default_rng(5)
    w = _window(random_demo('press_and_slide', rng), 1000.0, rng)
    keep = np.ones(len(w), bool)
    keep[len(w) // 3 : len(w) // 3 + 80] = False  # 80 ms of lost samples
    keep[rng.uniform(size=len(w)) < 0.2] = False  # and 20 % lost at random
    keep[[0, -1]] = True
    w2 = Samples(*(getattr(w, f)[keep] for f in SAMPLE_FIELDS))
    z, z2 = extract(w), extract(w2)
    for name in ('path_length_p', 'distance_p', 'mean_abs_f', 'work_linear', 'mean_abs_v'):
        assert z2[IDX[name]] == pytest.approx(z[IDX[name]], rel=0.03), name


def test_windows_too_short_or_broken_raise_value_error():
    t1 = np.array([0.0])
    one = _const_window(t1, np.zeros((1, 3)), np.ones((1, 3)))
    with pytest.raises(ValueError, match='at least 2 samples'):
        extract(one)
    same_t = _const_window(np.array([1.0, 1.0]), np.zeros((2, 3)), np.ones((2, 3)))
    with pytest.raises(ValueError, match='positive duration'):
        extract(same_t)
    t = np.arange(0, 0.005, 0.001)  # 4 ms at 1 kHz: shorter than one 20 ms bin
    with pytest.raises(ValueError, match='too short'):
        extract(_const_window(t, np.zeros((len(t), 3)), np.ones((len(t), 3))))
    t = np.arange(0, 1, 0.02)
    f = np.ones((len(t), 3))
    f[10] = np.nan
    with pytest.raises(ValueError, match='NaN'):
        extract(_const_window(t, np.zeros((len(t), 3)), f))


def test_two_samples_are_enough():
    z = extract(
        _const_window(np.array([0.0, 0.02]), np.array([[0, 0, 0], [0.001, 0, 0]]), np.ones((2, 3)))
    )
    assert z.shape == (N_FEATURES,) and np.isfinite(z).all()


def test_every_feature_finite_on_every_skill():
    Z = extract_many(
        [max(segment(it.samples), key=lambda s: s.duration) for it in make_interactions(2, seed=3)]
    )
    assert Z.shape == (16, N_FEATURES) and np.isfinite(Z).all()


def test_feature_extractor_is_a_pipeline_step():
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import MinMaxScaler

    its = make_interactions(2, seed=4)
    wins = [max(segment(it.samples), key=lambda s: s.duration) for it in its]
    Z = Pipeline([('f', FeatureExtractor()), ('s', MinMaxScaler())]).fit_transform(wins)
    assert Z.shape == (len(wins), N_FEATURES) and Z.min() >= -1e-12 and Z.max() <= 1 + 1e-12
    np.testing.assert_array_equal(
        FeatureExtractor().transform(extract_many(wins)), extract_many(wins)
    )


def test_orientation_noise_does_not_add_up_with_the_duration():
    """Features version 2: a tool that does not turn has no angular path, however long the
    contact and however noisy the orientation (below 3 deg/s); the orientation ratios stay
    0. Summed raw, the noise made path_length_o grow with the duration (IDs 2, 4, 27)."""
    rng = np.random.default_rng(4)
    out = []
    for dur in (1.0, 4.0):
        t = np.arange(0, dur, 0.02)
        n = len(t)
        rv = np.cumsum(rng.normal(0, 3e-4, (n, 3)), axis=0) * 0.2 + rng.normal(0, 2e-4, (n, 3))
        f = np.tile([0, 0, 15.0], (n, 1))
        out.append(extract(_const_window(t, np.zeros((n, 3)), f, rotvec=rv)))
    for z in out:
        assert z[IDX['mean_abs_w']] > 0.005  # the noise is there
        assert z[IDX['path_length_o']] < 0.01
        assert z[IDX['path_length_ratio_o']] == 0.0 == z[IDX['relative_spatial_variance_o']]


def test_the_shipped_models_features_are_reproduced_to_rounding():
    """The shipped default model keeps the features it was trained on, computed from the
    shipped dataset when it was made. Speeding up the extractor may move a feature by
    rounding only (sums taken in another order: the grid is now laid out row by row);
    anything more would be a changed definition, which needs FEATURES_VERSION + 1."""
    from kroco_ros.core.recognition.dataset import read_dataset
    from kroco_ros.core.recognition.model import SkillModel, default_model_path
    from kroco_ros.core.recognition.training import windows_from_dataset

    model = SkillModel.load(default_model_path())
    data = default_model_path().with_name(model.trained_on.split(' + ')[0])
    tw = windows_from_dataset(read_dataset(data))
    assert len(tw.features) == model.n_training_windows_ > 100
    np.testing.assert_allclose(tw.features, model.training_features_, rtol=1e-9, atol=1e-12)
    assert tw.skills == model.training_skills_
