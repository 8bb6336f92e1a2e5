"""`kroco bag repair`: copy what a bag holds into a new, complete bag.

For an unfinished MCAP recording (recorder killed: no footer, no metadata.yaml) that is
every message up to its last complete chunk, and the copy is a bag any rosbag2 reader
opens. Definitions and offered QoS are copied as stored, the CDR bytes as they are.
"""

from __future__ import annotations

from pathlib import Path

from .reader import BagReader
from .writer import BagWriter


def repair_bag(src: Path | str, dst: Path | str, storage: str = 'mcap') -> BagReader:
    """Write `src`'s readable messages to the new bag `dst`; returns the source reader."""
    reader = BagReader(src)
    with BagWriter(dst, storage) as writer:
        cids = {
            t.name: writer.add_topic(t.name, t.msgtype, t.qos, msgdef=t.msgdef or None)
            for t in reader.info.topics
        }
        for topic, t_ns, data in reader.messages():
            writer.write(cids[topic], t_ns, data)
    return reader
