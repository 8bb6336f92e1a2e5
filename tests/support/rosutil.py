"""Helpers for in-process ROS tests: spin an executor until a condition holds."""

from __future__ import annotations

import time


def spin_until(executor, cond, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        executor.spin_once(timeout_sec=0.01)
    return cond()


def wait_for_subscribers(executor, publishers, timeout_s: float = 5.0) -> bool:
    return spin_until(
        executor, lambda: all(p.get_subscription_count() > 0 for p in publishers), timeout_s
    )


class Listener:
    """A node in `context` that keeps every message of the given topics, with its own
    executor: `listener.got[topic]` is the list, `close()` tears both down."""

    def __init__(self, context, name: str, topics: dict, depth: int = 100):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.node = rclpy.create_node(name, context=context)
        self.got = {topic: [] for topic in topics}
        for topic, msg_type in topics.items():
            self.node.create_subscription(msg_type, topic, self.got[topic].append, depth)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
