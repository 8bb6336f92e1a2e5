"""Publish a recording with its original timing, the stored CDR bytes as they are.

Header stamps are not touched (they are inside the bytes); only the spacing between
messages is reproduced, scaled by `rate`, from the recorded log times. With `clock`, the
recording's time is published on /clock (rosgraph_msgs/Clock) so nodes running with
use_sim_time follow it. Everything is read and checked before the first publish
(reader.py), so a bad bag publishes nothing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from rclpy.duration import Duration
from rclpy.node import Node

from ..messages.qos import BAG_QOS, CLOCK_QOS
from ..messages.topics import CLOCK
from .reader import Message
from .ros import msg_class

# Reliable delivery of the last messages before the player exits, but never forever.
_ACK_TIMEOUT = Duration(seconds=5)


@dataclass
class PlayStats:
    published: int = 0
    late_max_s: float = 0.0  # worst lag behind the scheduled time
    wall_s: float = 0.0  # first to last publish
    drain_s: float = 0.0  # then until every subscriber acknowledged everything
    loops: int = 0


class Player:
    """Publishers for `topics` (name -> type, as stored) on `node`."""

    def __init__(self, node: Node, topics: dict[str, str], clock_hz: float = 0.0) -> None:
        self.node = node
        self.pubs = {
            name: node.create_publisher(msg_class(t), name, BAG_QOS) for name, t in topics.items()
        }
        self.clock_hz = clock_hz
        self.clock_pub = None
        if clock_hz > 0:
            from rosgraph_msgs.msg import Clock

            self._clock_cls = Clock
            self.clock_pub = node.create_publisher(Clock, CLOCK, CLOCK_QOS)

    def wait_for_subscribers(self, timeout_s: float) -> list[str]:
        """Wait until every topic, /clock included when it is published, has a subscriber
        (or the timeout); returns those without."""
        deadline = time.monotonic() + timeout_s
        pubs = dict(self.pubs)
        if self.clock_pub is not None:
            pubs[CLOCK] = self.clock_pub
        while True:
            missing = [n for n, p in pubs.items() if p.get_subscription_count() == 0]
            if not missing or time.monotonic() >= deadline:
                return missing
            time.sleep(0.02)

    def play(
        self,
        messages: list[Message],
        rate: float = 1.0,
        loop: bool = False,
        should_stop=lambda: False,
    ) -> PlayStats:
        """Publish `messages` (log-time order) at `rate` times their recorded pace. With
        `loop`, start again at the end; /clock then jumps back, as rosbag2's does."""
        stats = PlayStats()
        if not messages:
            return stats
        t_first = messages[0][1]
        pubs = self.pubs
        clock = self.clock_pub is not None
        period = 1.0 / self.clock_hz if clock else 0.0
        wall0 = time.monotonic()
        while True:
            start = time.monotonic()
            next_clock = start
            for topic, t_ns, data in messages:
                due = start + (t_ns - t_first) * 1e-9 / rate
                while True:
                    now = time.monotonic()
                    if clock and now >= next_clock:
                        # The recording's time now, on the clock's own beat (never past
                        # the message about to go out).
                        elapsed = min(now - start, (t_ns - t_first) * 1e-9 / rate)
                        self._publish_clock(t_first + int(elapsed * rate * 1e9))
                        next_clock = now + period
                    if now >= due:
                        break
                    time.sleep((min(due, next_clock) if clock else due) - now)
                stats.late_max_s = max(stats.late_max_s, now - due)
                pubs[topic].publish(data)
                stats.published += 1
                if should_stop():
                    stats.wall_s = time.monotonic() - wall0
                    return stats
            stats.loops += 1
            if not loop:
                break
        stats.wall_s = time.monotonic() - wall0
        for p in pubs.values():
            p.wait_for_all_acked(_ACK_TIMEOUT)
        stats.drain_s = time.monotonic() - wall0 - stats.wall_s
        return stats

    def _publish_clock(self, t_ns: int) -> None:
        assert self.clock_pub is not None  # called only when a clock is published
        m = self._clock_cls()
        m.clock.sec, m.clock.nanosec = divmod(int(t_ns), 1_000_000_000)
        self.clock_pub.publish(m)
