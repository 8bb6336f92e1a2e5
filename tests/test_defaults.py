"""The segmentation defaults have one place, core/segmentation.py SegmentationParams: the
segmenter node's parameter defaults read them, and config/kroco.yaml writes them out."""

from dataclasses import fields
from pathlib import Path

import yaml

from kroco_ros.core.segmentation import SegmentationParams
from kroco_ros.messages.sensors import PARAMETERS

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'kroco.yaml'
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
