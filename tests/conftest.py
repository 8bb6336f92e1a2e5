"""Shared test set-up: discovery stays on this machine, on a domain of this run's own.

Both variables are set before anything imports rclpy, and every child process a test
starts inherits them (use `ros_env()` for its environment).
"""

from __future__ import annotations

import os
import subprocess

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# A domain of this test run's own, so parallel runs (or a live graph) do not cross, and
# one of each pytest-xdist worker's own (gw0, gw1, ...: the run's domain plus its number;
# the workers inherit the run's KROCO_TEST_DOMAIN_ID). Domains stay within 100..232.
if 'KROCO_TEST_DOMAIN_ID' not in os.environ:
    os.environ['KROCO_TEST_DOMAIN_ID'] = str(100 + os.getpid() % 100)
os.environ['ROS_DOMAIN_ID'] = str(
    int(os.environ['KROCO_TEST_DOMAIN_ID'])
    + int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0').removeprefix('gw') or 0)
)

import pytest

TIERS = ('core', 'sim', 'lint', 'ros', 'processes')


def pytest_collection_modifyitems(items):
    """Mark each test with its tier, the folder it lives in (`-m core`, `-m "not processes"`),
    and run the slow ones first: with pytest-xdist the long process tests then run beside
    the many short ones instead of after them."""
    for item in items:
        tier = item.path.parent.name
        if tier in TIERS:
            item.add_marker(getattr(pytest.mark, tier))
    items.sort(key=lambda item: item.get_closest_marker('slow') is None)  # stable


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


@pytest.fixture
def small_filesystem(tmp_path):
    """mount(size) -> a new tmpfs of `size` ('256k', '2m') under tmp_path: a real disk
    that fills up, with the kernel's own ENOSPC (needs root and mount; the test is
    skipped otherwise). Unmounted afterwards."""
    mounted = []

    def mount(size: str):
        mnt = tmp_path / f'disk{len(mounted)}'
        mnt.mkdir()
        r = subprocess.run(
            ['mount', '-t', 'tmpfs', '-o', f'size={size}', 'tmpfs', str(mnt)],
            capture_output=True,
            text=True,
        )
        if r.returncode != 0:
            pytest.skip(f'cannot mount a small tmpfs here: {r.stderr.strip()}')
        mounted.append(mnt)
        return mnt

    try:
        yield mount
    finally:
        for mnt in mounted:
            subprocess.run(['umount', '-l', str(mnt)], capture_output=True)
