"""The segmentation defaults have one place, core/recognition/segmentation.py SegmentationParams: the
segmenter node's parameter defaults read them, and config/kroco.yaml writes them out."""

from dataclasses import fields
from pathlib import Path

import yaml

from kroco_ros.core.recognition.segmentation import SegmentationParams
from kroco_ros.messages.sensors import PARAMETERS

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'kroco.yaml'
NAMES = ('force_threshold', 'torque_threshold', 'gap_s', 'min_duration_s', 'min_samples')


def test_the_node_defaults_are_the_core_defaults():
    defaults = SegmentationParams()
    assert set(NAMES) <= {f.name for f in fields(SegmentationParams)}
    for name in NAMES:
        assert PARAMETERS[name] == getattr(defaults, name), name


def test_the_shipped_parameter_file_writes_out_the_core_defaults():
    params = yaml.safe_load(CONFIG.read_text())['kroco_segmenter']['ros__parameters']
    defaults = SegmentationParams()
    compared = [name for name in NAMES if name in params]
    assert compared == list(NAMES)  # every segmentation parameter is written out
    for name in compared:
        assert params[name] == getattr(defaults, name), name


def test_a_typed_record_converts_each_field_by_its_annotation():
    """What a profile or scene file gives (YAML numbers, lists) becomes the dataclass's
    types; fields it does not name keep their defaults; a value that does not convert
    is refused."""
    import pytest

    from kroco_ros.core.recognition.join import JoinParams
    from kroco_ros.core.validation import typed_record

    j = typed_record(
        JoinParams,
        {'max_pending': '7', 'sensor_position': [1, 2, 3], 'wrench_sign': -1, 'other': 'x'},
        gripper=False,
    )
    assert j.max_pending == 7 and j.sensor_position == (1.0, 2.0, 3.0) and j.wrench_sign == -1.0
    assert type(j.sensor_position[0]) is float and j.gripper is False
    assert j.pose_tolerance_s == JoinParams().pose_tolerance_s  # not named: the default
    s = typed_record(SegmentationParams, {'min_samples': 4.0, 'gap_s': 1})
    assert (s.min_samples, s.gap_s) == (4, 1.0) and type(s.gap_s) is float
    with pytest.raises(ValueError, match='could not convert'):
        typed_record(JoinParams, {'sensor_position': [1, 'x', 3]})
    with pytest.raises(ValueError, match='wrench_sign'):  # the dataclass's own check
        typed_record(JoinParams, {'wrench_sign': 2})
