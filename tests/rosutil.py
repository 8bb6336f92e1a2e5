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
    return spin_until(executor, lambda: all(p.get_subscription_count() > 0 for p in publishers),
                      timeout_s)
