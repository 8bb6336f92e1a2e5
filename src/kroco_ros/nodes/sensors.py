"""The segmenter node's import path for its sensor inputs, which live in
kroco_ros.messages.sensors (shared with `kroco label`). To go once nodes/segmenter.py
imports kroco_ros.messages directly."""

from kroco_ros.messages.sensors import PARAMETERS, SensorConfig, SensorInput

__all__ = ['PARAMETERS', 'SensorConfig', 'SensorInput']
