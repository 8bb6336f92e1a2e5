"""Write rosbag2 directories: MCAP (default) or sqlite3, from serialized CDR bytes.

`BagWriter` does what every storage shares (topics, counts, times, rosbag2's metadata,
what happens on a full disk); the file itself is one class per storage behind the small
`storage.Storage` interface: `storage_mcap.McapStorage` (chunks flushed at least every
`flush_interval_s`, so a recorder killed by SIGKILL loses at most that) and
`storage_sqlite3.Sqlite3Storage` (through rosbags' writer). Any rosbag2 reader then
decodes every message without kroco_msgs installed.
"""

from __future__ import annotations

import sqlite3
import time
from collections.abc import Sequence
from pathlib import Path

from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import dump_qos_v9

from .errors import BagWriteError
from .storage import ROSBAG2_VERSION, Storage
from .storage_mcap import McapStorage
from .storage_sqlite3 import Sqlite3Storage
from .typestore import definition_hash, kroco_typestore, msgdef_and_hash

#: What a storage raises when it cannot grow: OSError (ENOSPC, EFBIG), sqlite3's "disk full".
_STORAGE_ERRORS: tuple[type[Exception], ...] = (OSError, sqlite3.Error)
#: The storages by rosbag2's storage identifier (metadata.yaml `storage_identifier`).
STORAGE_PLUGINS: dict[str, type[Storage]] = {'mcap': McapStorage, 'sqlite3': Sqlite3Storage}
#: Marks bags this project wrote (rosbag2's metadata.yaml field `ros_distro`).
ROS_DISTRO = 'jazzy'


class BagWriter:
    """One rosbag2 recording: `add_topic`, then `write` CDR bytes, then `close`.

    A context manager; on an exception the bag is left as written so far (an MCAP bag
    then reads back up to its last flushed chunk, like one whose recorder was killed).
    """

    def __init__(
        self,
        path: Path | str,
        storage: str = 'mcap',
        *,
        compress: bool = True,
        chunk_bytes: int = 512 * 1024,
        flush_interval_s: float = 1.0,
    ) -> None:
        self.path = Path(path)
        if storage not in STORAGE_PLUGINS:
            raise BagWriteError(
                f'unknown storage {storage!r}; choose one of {", ".join(STORAGE_PLUGINS)}'
            )
        if self.path.exists():
            raise BagWriteError(
                f'{self.path} exists already; a recording never overwrites, choose a new path'
            )
        self.storage = storage
        self.compress = compress
        self.flush_interval_s = flush_interval_s
        self._topics: list[dict] = []  # per connection: name, type, hash, qos, count
        self._start_ns = 2**63 - 1
        self._end_ns = 0
        self._last_flush = time.monotonic()
        self.flushed_messages = 0  # messages safely in the file (MCAP)
        self._count = 0
        self._closed = False
        #: Why the storage stopped taking messages (a full disk, a file size limit), or None.
        self.write_error: str | None = None
        self.lost_messages = 0  # messages handed to write() after that
        try:
            self.path.mkdir(parents=True)
        except OSError as e:
            raise BagWriteError(f'cannot create {self.path}: {e.strerror}') from None
        self._storage = STORAGE_PLUGINS[storage](
            self.path, compress=compress, chunk_bytes=chunk_bytes
        )

    # -- public ---------------------------------------------------------------------
    def add_topic(
        self, topic: str, msgtype: str, qos: Sequence[Qos] = (), msgdef: str | None = None
    ) -> int:
        """Register a topic (absolute name) with its type; returns its connection id.
        The definition stored is the installed one, or `msgdef` (ros2msg text, e.g. copied
        from another bag) if given."""
        if not topic.startswith('/'):
            topic = '/' + topic
        if any(t['name'] == topic for t in self._topics):
            raise BagWriteError(f'topic {topic} added twice to {self.path}')
        try:
            if msgdef:
                rihs01 = definition_hash(msgtype, msgdef)
            else:
                msgdef, rihs01 = msgdef_and_hash(msgtype, kroco_typestore())
        except Exception as e:
            raise BagWriteError(f'unknown message type {msgtype} for {topic}: {e}') from None
        cid = self._storage.add_topic(topic, msgtype, msgdef, rihs01, list(qos))
        self._topics.append(
            {
                'id': cid,
                'name': topic,
                'type': msgtype,
                'hash': rihs01,
                'qos': list(qos),
                'count': 0,
            }
        )
        return cid

    def write(self, cid: int, timestamp_ns: int, data: bytes) -> None:
        """Append one serialized message received at `timestamp_ns` (rosbag2's log time).

        When the storage refuses to grow (ENOSPC, EFBIG under a file size limit), the
        error is kept in `write_error` and every later message is counted in
        `lost_messages` instead of written: the file is left as it is, which reads back up
        to its last complete chunk like the bag of a killed recorder."""
        if self.write_error is not None:
            self.lost_messages += 1
            return
        try:
            self._storage.write(cid, timestamp_ns, data)
        except _STORAGE_ERRORS as e:
            self._fail(e)
            self.lost_messages += 1
            return
        self._topic_by_id(cid)['count'] += 1
        self._count += 1
        if timestamp_ns < self._start_ns:
            self._start_ns = timestamp_ns
        if timestamp_ns > self._end_ns:
            self._end_ns = timestamp_ns
        if self.chunked and time.monotonic() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and push it to the file (MCAP); a no-op for sqlite3."""
        if self.chunked and not self._closed and self.write_error is None:
            try:
                self._storage.flush()
            except _STORAGE_ERRORS as e:
                self._fail(e)
            else:
                self.flushed_messages = self._count
        self._last_flush = time.monotonic()

    def _fail(self, e: Exception) -> None:
        why = getattr(e, 'strerror', None) or str(e)
        self.write_error = (
            f'{self.path}: the storage takes no more messages ({why}; a full disk or a file '
            f'size limit?): recording stopped; the {self.flushed_messages} messages up to the '
            'last flushed chunk stay readable'
        )

    @property
    def message_count(self) -> int:
        return self._count

    @property
    def chunked(self) -> bool:
        """Whether messages wait in a chunk for `flush` (MCAP): flush it periodically."""
        return self._storage.chunked

    def close(self) -> None:
        """Finish the storage file (MCAP summary and footer) and write metadata.yaml."""
        if self._closed:
            return
        self._closed = True
        if self.write_error is None:
            try:
                self._storage.finish(self._metadata())
            except _STORAGE_ERRORS as e:
                self._fail(e)
            else:
                if self.chunked:
                    self.flushed_messages = self._count
        if self.write_error is not None:
            self._storage.abandon()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        elif self.chunked and not self._closed:
            self.flush()  # keep what was written, as after a kill: no footer, no metadata
            self._closed = True
            self._storage.abandon()

    def _topic_by_id(self, cid: int) -> dict:
        # Connection ids are small and dense; a list scan beats a dict for 8 topics.
        for t in self._topics:
            if t['id'] == cid:
                return t
        raise BagWriteError(f'unknown connection id {cid} in {self.path}')

    def _metadata(self) -> dict:
        count = self._count
        start = self._start_ns if count else 0
        duration = (self._end_ns - self._start_ns) if count else 0
        return {
            'rosbag2_bagfile_information': {
                'version': ROSBAG2_VERSION,
                'storage_identifier': self.storage,
                'relative_file_paths': [self._storage.file_name],
                'duration': {'nanoseconds': duration},
                'starting_time': {'nanoseconds_since_epoch': start},
                'message_count': count,
                'topics_with_message_count': [
                    {
                        'topic_metadata': {
                            'name': t['name'],
                            'type': t['type'],
                            'serialization_format': 'cdr',
                            'offered_qos_profiles': dump_qos_v9(t['qos']),
                            'type_description_hash': t['hash'],
                        },
                        'message_count': t['count'],
                    }
                    for t in self._topics
                ],
                # MCAP compresses whole chunks inside the file (rosbag2's storage-level
                # compression), which rosbag2 does not report here.
                'compression_format': '',
                'compression_mode': '',
                'files': [
                    {
                        'path': self._storage.file_name,
                        'starting_time': {'nanoseconds_since_epoch': start},
                        'duration': {'nanoseconds': duration},
                        'message_count': count,
                    }
                ],
                'custom_data': {'writer': 'kroco_ros'},
                'ros_distro': ROS_DISTRO,
            }
        }
