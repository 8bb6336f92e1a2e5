"""The segmenter node's import path for the message conversions, which live in
kroco_ros.messages.convert (so the bag tools need not import the nodes package). To go
once nodes/segmenter.py imports kroco_ros.messages directly."""

from kroco_ros.messages.convert import still_window, warm_up_serialization, window_to_msg

__all__ = ['still_window', 'warm_up_serialization', 'window_to_msg']
