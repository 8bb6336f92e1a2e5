"""The shipped parameter files (config/kroco.yaml, config/demo.yaml, the profiles) name
only parameters the nodes declare (nodes/params.py, the segmenter's messages/sensors.py and
core/conditioning tables), each with a value of its default's ROS type: ROS refuses a
`250` for a double at start, and an unknown name is silently ignored."""

from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from kroco_ros.core.conditioning import PARAMETERS as CONDITIONING
from kroco_ros.messages.sensors import PARAMETERS as SENSORS
from kroco_ros.nodes import params as P

CONFIG = Path(__file__).resolve().parents[2] / 'config'
FILES = sorted([*CONFIG.glob('*.yaml'), *CONFIG.glob('profiles/*.yaml')])


def _defaults(*classes) -> dict:
    out = {}
    for c in classes:
        for f in fields(c):
            out[f.name] = list(f.default) if isinstance(f.default, tuple) else f.default
    return out


# node name -> every parameter it may declare, with its default (the driver: both scenes).
NODES = {
    'kroco_driver': _defaults(P.DriverSceneParams, P.TeachingDriverParams)
    | _defaults(P.BallBoxDriverParams),
    'kroco_segmenter': SENSORS | CONDITIONING,
    'kroco_classifier': _defaults(P.ClassifierParams),
    'kroco_policy': _defaults(P.PolicyParams),
    'kroco_executor': _defaults(P.ExecutorParams),
}


def _ros_type(v) -> object:
    return ('list', *sorted({type(x).__name__ for x in v})) if isinstance(v, list) else type(v)


def test_the_driver_scenes_agree_on_their_shared_names():
    teach, box = _defaults(P.TeachingDriverParams), _defaults(P.BallBoxDriverParams)
    for name in set(teach) & set(box):
        assert _ros_type(teach[name]) == _ros_type(box[name]), name


@pytest.mark.parametrize('path', FILES, ids=lambda p: str(p.relative_to(CONFIG)))
def test_a_parameter_file_names_declared_parameters_of_their_types(path):
    doc = yaml.safe_load(path.read_text())
    assert doc, path
    for node, section in doc.items():
        assert node in NODES, f'{node}: no such node'
        declared = NODES[node]
        for name, value in section['ros__parameters'].items():
            assert name in declared, f'{node}: {name} is no parameter of it'
            assert _ros_type(value) == _ros_type(declared[name]), f'{node}: {name} = {value!r}'
