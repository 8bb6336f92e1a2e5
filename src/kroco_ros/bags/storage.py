"""The one small interface every bag storage implements, and what the storages share.

As rosbags does (`rosbag2/storage_*.py` behind a Protocol): `BagWriter` keeps what all
storages share (topics, counts, times, metadata, what happens on a full disk) and hands
the file itself to one class per storage, found by name in its table of plugins
(writer.py). The storages import this module, a leaf, and never the writer.
"""

from __future__ import annotations

from io import StringIO
from pathlib import Path
from typing import Final, Protocol

from rosbags.interfaces import Qos
from ruamel.yaml import YAML

ROSBAG2_VERSION: Final = 9


def dump_yaml(obj) -> str:
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    out = StringIO()
    yaml.dump(obj, out)
    return out.getvalue()


class Storage(Protocol):
    """One storage's file inside a new bag directory `path` (which exists, empty)."""

    #: Messages sit in an open chunk until `flush` makes them durable (MCAP): the writer
    #: then flushes every `flush_interval_s` and keeps what was flushed on an exception.
    chunked: bool
    #: The storage file inside the bag directory.
    file_name: str

    def __init__(self, path: Path, *, compress: bool, chunk_bytes: int) -> None: ...

    def add_topic(self, topic: str, msgtype: str, msgdef: str, rihs01: str, qos: list[Qos]) -> int:
        """Register a topic; returns its connection id."""
        ...

    def write(self, cid: int, timestamp_ns: int, data: bytes) -> None: ...

    def flush(self) -> None:
        """Make what was written durable (a no-op where every write already is)."""
        ...

    def finish(self, metadata: dict) -> None:
        """Close the file completely, with rosbag2's metadata (metadata.yaml last)."""
        ...

    def abandon(self) -> None:
        """Let go of the file as it is, after a failure (no footer, no metadata)."""
        ...
