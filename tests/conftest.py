"""Shared test set-up: discovery stays on this machine, on a domain of this run's own.

Both variables are set before anything imports rclpy, and every child process a test
starts inherits them (use `ros_env()` for its environment).
"""

from __future__ import annotations

import os

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# A domain of this test run's own, so parallel runs (or a live graph) do not cross.
if 'KROCO_TEST_DOMAIN_ID' not in os.environ:
    os.environ['KROCO_TEST_DOMAIN_ID'] = str(100 + os.getpid() % 100)
os.environ['ROS_DOMAIN_ID'] = os.environ['KROCO_TEST_DOMAIN_ID']

import pytest


def ros_env(**extra: str) -> dict[str, str]:
    """Environment for a child process: isolated discovery, unbuffered output."""
    env = dict(os.environ)
    env.update(
        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
        ROS_DOMAIN_ID=os.environ['ROS_DOMAIN_ID'],
        PYTHONUNBUFFERED='1',
    )
    env.update(extra)
    return env


@pytest.fixture
def ros_context():
    """A fresh rclpy context per test, shut down afterwards."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)
