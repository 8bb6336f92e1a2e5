"""MCAP storage, written with the `mcap` library in the layout rosbag2's own MCAP plugin
uses (profile `ros2`, one `ros2msg` schema per type holding the full definition with its
dependencies, channel metadata `offered_qos_profiles`, zstd-compressed chunks).

Why not rosbags' own MCAP writer: it closes a chunk only every 1 MiB of data, which at
this project's rates is tens of seconds a recorder killed by SIGKILL would lose. Here
`flush` closes the chunk and pushes it to the file (see reader.py, "unfinished").
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import dump_qos_v9

from .storage import dump_yaml


class McapStorage:
    chunked = True

    def __init__(self, path: Path, *, compress: bool, chunk_bytes: int) -> None:
        from mcap.writer import CompressionType, Writer

        self.path = path
        self.file_name = f'{path.name}.mcap'
        self._file = (path / self.file_name).open('xb')
        self._mcap = Writer(
            self._file,
            chunk_size=chunk_bytes,
            compression=CompressionType.ZSTD if compress else CompressionType.NONE,
        )
        self._mcap.start(profile='ros2', library='kroco_ros')
        self._schemas: dict[str, int] = {}

    def add_topic(self, topic: str, msgtype: str, msgdef: str, rihs01: str, qos: list[Qos]) -> int:
        schema_id = self._schemas.get(msgtype)
        if schema_id is None:
            schema_id = self._mcap.register_schema(msgtype, 'ros2msg', msgdef.encode())
            self._schemas[msgtype] = schema_id
        return self._mcap.register_channel(
            topic,
            'cdr',
            schema_id,
            {'offered_qos_profiles': dump_yaml(dump_qos_v9(qos)).strip() if qos else ''},
        )

    def write(self, cid: int, timestamp_ns: int, data: bytes) -> None:
        self._mcap.add_message(cid, timestamp_ns, data, timestamp_ns)

    def flush(self) -> None:
        self._mcap.flush()
        self._file.flush()

    def finish(self, metadata: dict) -> None:
        self._mcap.add_metadata(
            'rosbag2',
            {'serialized_metadata': dump_yaml(metadata['rosbag2_bagfile_information'])},
        )
        self._mcap.finish()
        self._file.close()
        # metadata.yaml last and atomically: its presence says "this bag was closed".
        tmp = self.path / 'metadata.yaml.tmp'
        try:
            tmp.write_text(dump_yaml(metadata))
            tmp.replace(self.path / 'metadata.yaml')
        finally:
            tmp.unlink(missing_ok=True)

    def abandon(self) -> None:
        # Without metadata.yaml the reader takes the file as unfinished and reads it up to
        # its last complete chunk; closing may fail to flush the buffer again.
        with contextlib.suppress(OSError):
            self._file.close()
