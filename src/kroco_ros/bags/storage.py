"""The one small interface every bag storage implements, and the table of storages.

As rosbags does (`rosbag2/storage_*.py` behind a Protocol): `BagWriter` keeps what all
storages share (topics, counts, times, metadata, what happens on a full disk) and hands
the file itself to one class per storage, found by name in `STORAGES`.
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
    #: Messages sit in an open chunk until `flush` makes them durable (MCAP): the writer
    #: then flushes every `flush_interval_s` and keeps what was flushed on an exception.
    chunked: bool
    #: The storage file inside the bag directory.
    file_name: str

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


def open_storage(name: str, path: Path, compress: bool, chunk_bytes: int) -> Storage:
    from .storage_mcap import McapStorage
    from .storage_sqlite3 import Sqlite3Storage

    table: dict[str, type] = {'mcap': McapStorage, 'sqlite3': Sqlite3Storage}
    return table[name](path, compress=compress, chunk_bytes=chunk_bytes)


STORAGES = ('mcap', 'sqlite3')
