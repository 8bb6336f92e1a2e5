"""Each default has one place, the core dataclass of its parameters: SegmentationParams,
JoinParams and FingerParams (the segmenter's sensor join and fingers), ConditioningParams.
The segmenter node's parameter defaults are read from them, and config/kroco.yaml writes
the segmentation ones out."""

from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from kroco_ros.core.conditioning import PARAMETERS as CONDITIONING
from kroco_ros.core.conditioning import ConditioningParams, RezeroParams, conditioning_params
from kroco_ros.core.gripper import FingerParams
from kroco_ros.core.recognition.join import JoinParams
from kroco_ros.core.recognition.segmentation import SegmentationParams
from kroco_ros.messages.sensors import PARAMETERS, SensorConfig

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'kroco.yaml'
NAMES = ('force_threshold', 'torque_threshold', 'gap_s', 'min_duration_s', 'min_samples')


# (dataclass, the prefix of its parameters' names, its fields that are no parameter)
SEGMENTER_PARAMS = [
    (SegmentationParams, '', ()),
    (JoinParams, '', ('gripper',)),  # follows from gripper_source
    (FingerParams, 'gripper_', ()),
]


@pytest.mark.parametrize(
    ('cls', 'field', 'name'),
    [
        (cls, f.name, prefix + f.name)
        for cls, prefix, skip in SEGMENTER_PARAMS
        for f in fields(cls)
        if f.name not in skip
    ],
    ids=lambda x: x if isinstance(x, str) else x.__name__,
)
def test_each_segmenter_parameter_defaults_to_its_core_field(cls, field, name):
    """What the node declares (messages/sensors.py PARAMETERS) is the field's default, of
    the same type; a tuple as a list, as ROS array parameters are."""
    default = getattr(cls(), field)
    declared = PARAMETERS[name]
    if isinstance(default, tuple):
        assert isinstance(declared, list)
        assert [(x, type(x)) for x in declared] == [(x, type(x)) for x in default]
    else:
        assert (declared, type(declared)) == (default, type(default))


def test_the_segmenter_defaults_give_the_core_defaults():
    config = SensorConfig.from_parameters({})
    assert config.segmentation == SegmentationParams()
    assert config.join == JoinParams()
    assert config.fingers == FingerParams()


# The flat conditioning parameter -> the field it sets; `payload` is set by two of them
# (compensate_payload, payload_file), `rezero` by its `enabled`.
CONDITIONING_FIELDS = {
    'filter_cutoff_hz': (ConditioningParams, 'cutoff_hz'),
    'filter_rate_hz': (ConditioningParams, 'rate_hz'),
    'filter_order': (ConditioningParams, 'order'),
    'driver_subtracts_payload': (ConditioningParams, 'driver_subtracts_payload'),
    'rezero_when_still': (RezeroParams, 'enabled'),
}


@pytest.mark.parametrize('name', sorted(CONDITIONING_FIELDS))
def test_each_conditioning_parameter_defaults_to_its_core_field(name):
    cls, field = CONDITIONING_FIELDS[name]
    default = getattr(cls(), field)
    assert (CONDITIONING[name], type(CONDITIONING[name])) == (default, type(default))


def test_the_conditioning_parameters_give_the_core_defaults():
    """Every field of ConditioningParams: the flat parameters (core/conditioning.py
    PARAMETERS, which the segmenter declares) give the dataclass's defaults, no payload
    among them."""
    covered = {f for cls, f in CONDITIONING_FIELDS.values() if cls is ConditioningParams}
    assert {f.name for f in fields(ConditioningParams)} == covered | {'payload', 'rezero'}
    assert (CONDITIONING['compensate_payload'], CONDITIONING['payload_file']) == (False, '')
    assert conditioning_params(**CONDITIONING) == ConditioningParams()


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
    with pytest.raises(
        ValueError, match=r"^parameter sensor_position = \[1, 'x', 3\]: must be a list of numbers$"
    ):
        typed_record(JoinParams, {'sensor_position': [1, 'x', 3]})
    with pytest.raises(
        ValueError, match=r'^parameter gripper_open_width = True: must be a number$'
    ):
        typed_record(FingerParams, {'open_width': True})  # named by its parameter
    with pytest.raises(ValueError, match=r'^parameter min_samples = 2\.5: must be an integer$'):
        typed_record(SegmentationParams, {'min_samples': 2.5})  # not quietly 2
    with pytest.raises(
        ValueError, match=r'^parameter wrench_sign = 2\.0: must be one of 1\.0, -1\.0$'
    ):
        typed_record(JoinParams, {'wrench_sign': 2})  # the dataclass's own check
