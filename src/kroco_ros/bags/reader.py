"""Read rosbag2 recordings (MCAP or sqlite3) as (topic, log time, CDR bytes), checked.

Bags here are small (minutes of teaching, a few MB), so a bag is read completely when it
is opened: every chunk is decompressed and its CRC checked before anyone uses a message.
A player or labeller therefore finds a damaged bag before it publishes or prints
anything (issue 5, item 7).

Finished and unfinished MCAP bags: the writer (writer.py) writes metadata.yaml only when
it closes a bag, as rosbag2 does. So
- metadata.yaml present: the bag claims to be complete; an MCAP file that ends before its
  footer is then truncated (BagCorruptError);
- metadata.yaml absent, MCAP file present: the recorder was stopped without closing
  (SIGKILL, power loss). Everything up to the last complete chunk is read and `unfinished`
  says so; a partial last chunk is all that is lost.
sqlite3 bags are read through rosbags' AnyReader.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from ..messages.topics import CONTRACT_TOPICS
from .errors import BagContentError, BagCorruptError, BagNotFoundError
from .typestore import (
    definition_hash,
    kroco_typestore,
    msgdef_and_hash,
    normalise_topic,
)


@dataclass
class TopicInfo:
    name: str  # as stored, absolute ('/wrench')
    msgtype: str  # 'geometry_msgs/msg/WrenchStamped'
    count: int = 0
    msgdef: str = ''  # stored ros2msg definition ('' if the bag has none)
    encoding: str = 'ros2msg'
    qos: list = field(default_factory=list)  # offered QoS profiles (rosbags Qos), if stored


@dataclass
class BagInfo:
    path: Path
    storage: str  # 'mcap' or 'sqlite3'
    topics: list[TopicInfo]
    start_ns: int
    end_ns: int
    size_bytes: int
    compression: str  # e.g. 'zstd (chunks)' or 'zstd (message)' or 'none'
    unfinished: bool = False  # recorder stopped without closing; read to the last chunk
    lost_bytes: int = 0  # unreadable tail of an unfinished bag
    warnings: list[str] = field(default_factory=list)

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics)

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) * 1e-9 if self.message_count else 0.0

    def topic(self, name: str) -> TopicInfo | None:
        want = '/' + normalise_topic(name)
        return next((t for t in self.topics if t.name == want), None)


Message = tuple[str, int, bytes]  # (topic as stored, log time [ns], CDR bytes)


class BagReader:
    """A whole recording in memory: `info`, then `messages()` in log-time order."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagNotFoundError(f'{self.path}: no such file or directory')
        if self.path.is_file():
            if self.path.suffix == '.mcap':
                self._read_mcap(self.path, claims_complete=False, storage_dir=self.path)
            elif self.path.suffix == '.db3':
                raise BagNotFoundError(f'{self.path}: give the bag directory, not its .db3 file')
            else:
                raise BagNotFoundError(f'{self.path} is not a rosbag2 directory or .mcap file')
            return
        meta = self.path / 'metadata.yaml'
        mcaps = sorted(self.path.glob('*.mcap'))
        db3s = sorted(self.path.glob('*.db3*'))
        if meta.exists():
            storage = _storage_from_metadata(meta)
        elif mcaps:
            storage = 'mcap'
        elif db3s:
            raise BagCorruptError(
                f'{self.path}: sqlite3 bag without metadata.yaml (its '
                'recorder did not finish); it cannot be read'
            )
        else:
            raise BagNotFoundError(
                f'{self.path} is not a rosbag2 bag (no metadata.yaml, no .mcap file)'
            )
        if storage == 'mcap':
            if not mcaps:
                raise BagCorruptError(
                    f'{self.path}: metadata.yaml names MCAP storage but there is no .mcap file'
                )
            if len(mcaps) > 1:
                raise BagContentError(
                    f'{self.path}: split bags ({len(mcaps)} .mcap files) are not supported'
                )
            self._read_mcap(mcaps[0], claims_complete=meta.exists(), storage_dir=self.path)
        elif storage == 'sqlite3':
            self._read_sqlite3()
        else:
            raise BagContentError(
                f'{self.path}: storage {storage!r} is not supported (mcap or sqlite3)'
            )

    # -- public ---------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None) -> list[Message]:
        """Messages of the given topics (all if None), ordered by log time."""
        if topics is None:
            return self._messages
        want = {'/' + normalise_topic(t) for t in topics}
        return [m for m in self._messages if m[0] in want]

    def deserialize(self, data: bytes, msgtype: str):
        """A rosbags message object (pure Python, no rclpy) from CDR bytes."""
        return kroco_typestore().deserialize_cdr(data, msgtype)

    def check_contract(
        self, required: Iterable[str] = (), wanted: Iterable[str] | None = None
    ) -> None:
        """Raise BagContentError unless every `required` topic is there and every contract
        topic present (or in `wanted`) has the contract's type and definition."""
        info = self.info
        for name in required:
            if info.topic(name) is None:
                have = ', '.join(t.name for t in info.topics) or 'none'
                raise BagContentError(
                    f'{self.path} has no topic /{normalise_topic(name)} (topics: {have})'
                )
        names = (
            {normalise_topic(t) for t in wanted}
            if wanted is not None
            else {normalise_topic(t.name) for t in info.topics}
        )
        for name in sorted(names):
            t = info.topic(name)
            base = name.rsplit('/', 1)[-1]  # a namespace moves a contract topic
            if t is None or base not in CONTRACT_TOPICS:
                continue
            expected = CONTRACT_TOPICS[base]
            if t.msgtype != expected:
                raise BagContentError(
                    f'{self.path}: topic {t.name} has type {t.msgtype}, '
                    f'the contract says {expected}'
                )
            if not t.msgdef.strip():
                raise BagContentError(
                    f'{self.path}: topic {t.name} ({t.msgtype}) has no message '
                    'definition stored; record it again with `kroco bag record`'
                )
            if definition_hash(t.msgtype, t.msgdef) != msgdef_and_hash(t.msgtype)[1]:
                raise BagContentError(
                    f'{self.path}: topic {t.name} stores a {t.msgtype} '
                    "definition that differs from the contract's (an old or "
                    'foreign kroco_msgs?)'
                )

    # -- MCAP -----------------------------------------------------------------------
    def _read_mcap(self, file: Path, claims_complete: bool, storage_dir: Path) -> None:
        from mcap.records import Channel, Chunk, Footer, Schema
        from mcap.records import Message as McapMessage
        from mcap.stream_reader import StreamReader

        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        messages: list[tuple[int, int, bytes]] = []  # (channel id, log time [ns], CDR)
        compressions: set[str] = set()
        finished = False
        good_offset = 8  # end of the last complete record read (after the magic)
        size = file.stat().st_size
        with file.open('rb') as f:
            head = f.read(len(_MCAP_MAGIC))
            f.seek(0)
        if head != _MCAP_MAGIC:
            # Only a file that starts like MCAP and stops is cut short; anything else never
            # was an MCAP file (a renamed text file, another format).
            if not _MCAP_MAGIC.startswith(head):
                raise BagCorruptError(
                    f'{file}: not an MCAP file, or corrupt (it does not start as MCAP does)'
                )
            raise BagCorruptError(
                f'{file}: empty MCAP file ({size} bytes, its recorder wrote nothing)'
            )
        with file.open('rb') as f:
            # emit_chunks: a chunk's messages are used only once the whole chunk has been
            # read and its CRC checked, so a partly written chunk adds nothing.
            reader = StreamReader(f, emit_chunks=True, validate_crcs=True)
            try:
                for rec in reader.records:
                    if isinstance(rec, Chunk):
                        compressions.add(rec.compression or 'none')
                        for r in _break_chunk(rec):
                            self._mcap_record(r, schemas, channels, messages)
                    elif isinstance(rec, (Schema, Channel, McapMessage)):
                        self._mcap_record(rec, schemas, channels, messages)
                    elif isinstance(rec, Footer):
                        finished = True
                    if not finished:
                        good_offset = f.tell()
            except Exception as e:
                if _is_damage(e) or not _cut_short(file, good_offset, size):
                    # CRC mismatch, bad magic, undecompressable chunk, garbage record...
                    raise BagCorruptError(
                        f'{file}: corrupt MCAP ({type(e).__name__}: {e})'.replace('\n', ' ')
                    ) from None
                if claims_complete:
                    raise BagCorruptError(
                        f'{file}: truncated (the file ends before its MCAP '
                        'footer although metadata.yaml says the bag was '
                        'closed)'
                    ) from None
                # else: unfinished recording, keep what was complete
        topics: dict[int, TopicInfo] = {}
        for cid, ch in channels.items():
            sch = schemas.get(ch.schema_id)
            topics[cid] = TopicInfo(
                ch.topic,
                sch.name if sch else '',
                msgdef=sch.data.decode('utf-8', 'replace') if sch else '',
                encoding=sch.encoding if sch else '',
                qos=_qos(ch.metadata.get('offered_qos_profiles', '')),
            )
        by_id = {cid: t.name for cid, t in topics.items()}
        out: list[Message] = []
        for cid, t_ns, data in messages:
            name = by_id.get(cid)
            if name is None:
                raise BagCorruptError(f'{file}: a message refers to unknown channel {cid}')
            topics[cid].count += 1
            out.append((name, t_ns, data))
        comp = ', '.join(sorted(c for c in compressions)) or 'none'
        self._keep(
            out,
            'mcap',
            topics.values(),
            size,
            f'{comp} (chunks)',
            unfinished=not finished,
            lost_bytes=0 if finished else size - good_offset,
        )
        if not finished:
            self.info.warnings.append(
                f'{storage_dir}: unfinished bag (its recorder was stopped without closing it): '
                f'read {len(out)} messages up to the last complete chunk, '
                f'{self.info.lost_bytes} bytes after it are lost'
            )

    @staticmethod
    def _mcap_record(rec, schemas, channels, messages) -> None:
        from mcap.records import Channel, Schema
        from mcap.records import Message as McapMessage

        if isinstance(rec, McapMessage):
            messages.append((rec.channel_id, rec.log_time, rec.data))
        elif isinstance(rec, Schema):
            schemas.setdefault(rec.id, rec)
        elif isinstance(rec, Channel):
            channels.setdefault(rec.id, rec)

    # -- sqlite3 --------------------------------------------------------------------
    def _read_sqlite3(self) -> None:
        from rosbags.highlevel import AnyReader
        from rosbags.rosbag2 import ReaderError

        try:
            with AnyReader([self.path], default_typestore=kroco_typestore()) as r:
                topics: dict[str, TopicInfo] = {}
                for c in r.connections:
                    topics.setdefault(
                        c.topic,
                        TopicInfo(
                            c.topic,
                            c.msgtype,
                            msgdef=c.msgdef.data,
                            encoding='ros2msg' if c.msgdef.format.name == 'MSG' else 'ros2idl',
                            qos=list(getattr(c.ext, 'offered_qos_profiles', []) or []),
                        ),
                    )
                out = []
                for con, t_ns, data in r.messages():
                    topics[con.topic].count += 1
                    out.append((con.topic, t_ns, bytes(data)))
                comp = getattr(r.readers[0], 'compression_format', None) or 'none'
                mode = getattr(r.readers[0], 'compression_mode', None) or ''
        except ReaderError as e:
            raise BagCorruptError(f'{self.path}: {e}'.replace('\n', ' ')) from None
        except Exception as e:
            raise BagCorruptError(
                f'{self.path}: corrupt sqlite3 bag ({type(e).__name__}: {e})'.replace('\n', ' ')
            ) from None
        size = sum(p.stat().st_size for p in self.path.iterdir() if p.is_file())
        self._keep(out, 'sqlite3', topics.values(), size, f'{comp} ({mode})' if mode else comp)

    def _keep(self, out: list[Message], storage: str, topics, size: int, compression: str, **more):
        """Keep a storage's messages in time order and describe the bag (BagInfo)."""
        out.sort(key=lambda m: m[1])  # stable: keeps arrival order for equal times
        self._messages = out
        self.info = BagInfo(
            path=self.path,
            storage=storage,
            topics=list(topics),
            start_ns=out[0][1] if out else 0,
            end_ns=out[-1][1] if out else 0,
            size_bytes=size,
            compression=compression,
            **more,
        )


_MCAP_MAGIC = b'\x89MCAP0\r\n'


def _cut_short(file: Path, offset: int, size: int) -> bool:
    """Whether the file ends inside the record starting at `offset` (a cut, not damage)."""
    import struct

    with file.open('rb') as f:
        f.seek(offset)
        head = f.read(9)
    if len(head) < 9:
        return True
    (length,) = struct.unpack_from('<Q', head, 1)
    return offset + 9 + length > size


def _is_damage(e: Exception) -> bool:
    """Errors that a cut file cannot cause: wrong checksums or magic are damage."""
    from mcap.exceptions import InvalidMagic
    from mcap.stream_reader import CRCValidationError

    return isinstance(e, (CRCValidationError, InvalidMagic))


def _break_chunk(chunk) -> list:
    from mcap.stream_reader import breakup_chunk

    return list(breakup_chunk(chunk, validate_crc=True))


def _storage_from_metadata(meta: Path) -> str:
    from ruamel.yaml import YAML, YAMLError

    try:
        doc = YAML(typ='safe').load(meta.read_text())
        return str(doc['rosbag2_bagfile_information']['storage_identifier'])
    except (YAMLError, KeyError, TypeError, UnicodeDecodeError) as e:
        raise BagCorruptError(f'{meta}: unreadable rosbag2 metadata ({type(e).__name__})') from None


def _qos(text: str) -> list:
    """Offered QoS profiles from an MCAP channel's metadata ([] if none or unreadable:
    QoS is advice for a player, never a reason to refuse a bag)."""
    if not text:
        return []
    from rosbags.rosbag2.metadata import parse_qos

    try:
        return parse_qos(text)
    except Exception:
        return []
