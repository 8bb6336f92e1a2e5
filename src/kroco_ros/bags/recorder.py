"""Record topics of a running graph into a rosbag2 directory, as raw CDR bytes.

Subscriptions are raw (rclpy hands over the serialized bytes, docs/ros_wheels.md), so no Python
message object is built on the hot path: bytes go from DDS to the MCAP chunk as they
are. A topic is added to the bag when its first message arrives, with the QoS its
publishers offer (as rosbag2 records them). A timer flushes the open chunk at least every
`flush_interval_s`, so a recorder killed with SIGKILL loses at most that much.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.node import Node
from rclpy.qos import QoSProfile

from ..messages.qos import BAG_QOS
from ..messages.topics import CONTRACT_TOPICS
from .ros import msg_class, offered_qos
from .typestore import normalise_topic
from .writer import BagWriter


class Recorder:
    """Subscribe `topics` (contract names, relative: a namespace moves them) on `node`
    and write everything to `writer`."""

    def __init__(
        self,
        node: Node,
        writer: BagWriter,
        topics: list[str],
        on_flush: Callable[[int], None] | None = None,
        extra: dict[str, tuple[str, QoSProfile]] | None = None,
    ) -> None:
        """`extra`: more topics, name -> (msgtype, QoS), e.g. a profile's sensor topics."""
        self.node = node
        self.writer = writer
        self.on_flush = on_flush
        self.counts: dict[str, int] = {}
        self._cids: dict[str, int] = {}
        self._subs = []
        wanted = {
            normalise_topic(n): (CONTRACT_TOPICS[normalise_topic(n)], BAG_QOS) for n in topics
        }
        wanted.update(extra or {})
        for name, (msgtype, qos) in wanted.items():
            sub = node.create_subscription(
                msg_class(msgtype), name, self._callback(name, msgtype), qos, raw=True
            )
            self._subs.append(sub)
        if writer.chunked:
            node.create_timer(writer.flush_interval_s, self.flush)

    def _callback(self, name: str, msgtype: str):
        resolved = self.node.resolve_topic_name(name)
        write = self.writer.write
        clock = time.time_ns

        def on_message(data: bytes) -> None:
            # Receive time as the log time, like rosbag2; stamps stay in the CDR bytes.
            t = clock()
            cid = self._cids.get(resolved)
            if cid is None:
                cid = self.writer.add_topic(resolved, msgtype, offered_qos(self.node, resolved))
                self._cids[resolved] = cid
            write(cid, t, data)
            self.counts[resolved] = self.counts.get(resolved, 0) + 1

        return on_message

    def flush(self) -> None:
        before = self.writer.flushed_messages
        self.writer.flush()
        if self.on_flush is not None and self.writer.flushed_messages != before:
            self.on_flush(self.writer.flushed_messages)

    def close(self) -> None:
        for sub in self._subs:
            self.node.destroy_subscription(sub)
        self._subs = []
        self.writer.close()
