"""sqlite3 storage through rosbags' writer, messages zstd-compressed one by one as
rosbag2's `--compression-mode message` does. Every write is in the database at once, so
there is nothing to flush; rosbags writes metadata.yaml itself."""

from __future__ import annotations

import contextlib
import sqlite3
from pathlib import Path

from rosbags.interfaces import Connection, Qos

from .storage import ROSBAG2_VERSION


class Sqlite3Storage:
    chunked = False

    def __init__(self, path: Path, *, compress: bool, chunk_bytes: int) -> None:
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        # rosbags refuses an existing directory; ours was created to claim the path first.
        path.rmdir()
        self._rb = Writer(path, version=ROSBAG2_VERSION, storage_plugin=StoragePlugin.SQLITE3)
        if compress:
            self._rb.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
        self._rb.open()
        self._conns: dict[int, Connection] = {}
        self.file_name = f'{path.name}.db3'
        self._closed = False

    def add_topic(self, topic: str, msgtype: str, msgdef: str, rihs01: str, qos: list[Qos]) -> int:
        conn = self._rb.add_connection(
            topic, msgtype, msgdef=msgdef, rihs01=rihs01, offered_qos_profiles=qos
        )
        self._conns[conn.id] = conn
        return conn.id

    def write(self, cid: int, timestamp_ns: int, data: bytes) -> None:
        self._rb.write(self._conns[cid], timestamp_ns, data)

    def flush(self) -> None:
        pass

    def finish(self, metadata: dict) -> None:
        self._closed = True
        self._rb.close()

    def abandon(self) -> None:
        # Close the database as far as it goes (a full disk may refuse the last commit).
        if not self._closed:
            self._closed = True
            with contextlib.suppress(OSError, sqlite3.Error):
                self._rb.close()
