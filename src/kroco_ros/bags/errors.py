"""Errors of the bag layer: each says what is wrong with which bag, in one line.

The CLI prints `str(error)` as it is, so the message names the path and what to do.
"""

from __future__ import annotations


class BagError(Exception):
    """Base class: a bag cannot be written, read or played as asked."""


class BagNotFoundError(BagError):
    """The path does not exist or is not a rosbag2 directory or file."""


class BagCorruptError(BagError):
    """The bag is truncated, damaged or not a bag this layer can read."""


class BagContentError(BagError):
    """The bag is readable but lacks the topics or type definitions asked for, or a topic
    has a type that differs from the contract's."""


class BagWriteError(BagError):
    """A recording cannot be created (existing path, bad storage name...)."""
