"""Every test lives in the tier its imports say it belongs to, so that a tier can be run
alone and trusted (`make test-fast` runs core and lint, `make test-sim` the simulator):

- tests/core: the pure core, in this process: no ROS, no simulator, no child process;
- tests/sim: the simulator (PyBullet) and what is checked on its demonstrations, in
  this process: no ROS, no child process;
- tests/lint: static checks of the tree: no ROS (the tools they run are child processes);
- tests/ros: rclpy and the built kroco_msgs in this process, no child process;
- tests/processes: starts the real executables or other Python processes.

Read from each file's syntax tree; and the core, sim and lint test modules are imported in a
fresh interpreter, which must not have loaded rclpy or kroco_msgs afterwards (an import
through kroco_ros counts too; the plain message types kroco_ros.messages uses, such as
builtin_interfaces, need no ROS graph and may load).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parents[1]
TIERS = ('core', 'sim', 'lint', 'ros', 'processes')
SIMULATOR = ('kroco_ros.sim', 'pybullet', 'pybullet_utils', 'support.sim_checks')
ROS = ('rclpy', 'kroco_msgs', 'geometry_msgs', 'sensor_msgs', 'std_msgs', 'builtin_interfaces')
RUNTIME = ('rclpy', 'kroco_msgs')
PROCESSES = ('subprocess', 'multiprocessing', 'support.processes', 'support.soak')


def _uses(path: Path) -> tuple[set[str], set[str]]:
    """(top-level names of every module the file imports, also by `pytest.importorskip`,
    names of every function parameter) in the file at `path`."""
    mods, params = set(), set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == 'importorskip'
            and node.args
            and isinstance(node.args[0], ast.Constant)
        ):
            mods.add(str(node.args[0].value))
        elif isinstance(node, ast.Import):
            mods |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            mods.add(node.module)
        elif isinstance(node, ast.FunctionDef):
            params |= {a.arg for a in node.args.args}
    return mods, params


def _touches(mods: set[str], names) -> set[str]:
    return {m for m in mods if any(m == n or m.startswith(n + '.') for n in names)}


ALL = sorted(TESTS.rglob('test_*.py'))


def test_every_test_file_is_in_a_tier():
    outside = [str(p.relative_to(TESTS)) for p in ALL if p.parent.name not in TIERS]
    assert not outside, f'put these in one of tests/{{{",".join(TIERS)}}}/: {outside}'


@pytest.mark.parametrize('path', ALL, ids=lambda p: str(p.relative_to(TESTS)))
def test_the_file_is_in_the_tier_its_imports_say(path: Path):
    tier = path.parent.name
    mods, params = _uses(path)
    ros = _touches(mods, ROS) | ({'ros_context'} & params)
    procs = _touches(mods, PROCESSES)
    sim = _touches(mods, SIMULATOR)
    if tier in ('core', 'sim', 'lint'):
        assert not ros, f'uses ROS ({sorted(ros)}): tests/ros or tests/processes'
    if tier in ('core', 'sim', 'ros'):
        assert not procs, f'starts processes ({sorted(procs)}): tests/processes'
    if tier == 'core':
        assert not sim, f'uses the simulator ({sorted(sim)}): tests/sim'
    if tier == 'sim':
        assert sim, 'uses no simulator: tests/core'
    if tier == 'ros':
        assert ros, 'uses no ROS: tests/core'
    if tier == 'processes':
        assert procs, 'starts no process: a lower tier'


def test_importing_the_core_sim_and_lint_tests_loads_no_ros():
    names = [f'{p.parent.name}.{p.stem}' for p in ALL if p.parent.name in ('core', 'sim', 'lint')]
    code = (
        'import importlib, sys\n'
        f'sys.path[:0] = [{str(TESTS)!r}] + [{str(TESTS)!r} + "/" + d for d in ("core", "sim", "lint")]\n'
        f'for n in {[n.split(".")[1] for n in names]!r}: importlib.import_module(n)\n'
        f'print(sorted(m for m in {RUNTIME!r} if m in sys.modules))\n'
    )
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == '[]', f'loaded {r.stdout.strip()} on import'


def test_the_rules_see_what_they_check(tmp_path):
    # The checks above must see a lazy import and a fixture parameter, or they pass vacuously.
    f = tmp_path / 'test_x.py'
    f.write_text(
        'def test_a(ros_context):\n    import subprocess\n    from rclpy.node import Node\n'
    )
    mods, params = _uses(f)
    assert _touches(mods, ROS) == {'rclpy.node'} and 'ros_context' in params
    assert _touches(mods, PROCESSES) == {'subprocess'}
