"""Layers point down, and the two missions keep to their own rooms: each part of kroco_ros
imports only the parts below it.

The parts (docs/architecture.md): `core` (the pieces both missions share) with
`core.recognition` (skill recognition, the first paper) and `core.policy` (the force
policy, the second paper) on it, which never import each other; `sim` (the Panda and its
tools) with `sim.teaching` (demonstrations of the eight skills) and `sim.ballbox` (the
policy's task) on it, likewise apart; then the adapters.

Walks every module's syntax tree (imports inside functions too, relative ones resolved),
so a lazy upward import is caught as well as a top-level one.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / 'src' / 'kroco_ros'

BELOW_NODES = {
    'core',
    'core.recognition',
    'core.policy',
    'messages',
    'bags',
    'sim',
    'sim.teaching',
    'sim.ballbox',
}
# part -> the parts it may import (itself always allowed).
ALLOWED = {
    'core': set(),
    'core.recognition': {'core'},
    'core.policy': {'core'},
    'messages': {'core', 'core.recognition'},
    'bags': {'core', 'core.recognition', 'core.policy', 'messages'},
    'sim': {'core'},
    'sim.teaching': {'core', 'core.recognition', 'sim'},
    'sim.ballbox': {'core', 'core.policy', 'sim'},
    'nodes': BELOW_NODES,
    'launch': BELOW_NODES | {'nodes'},
    'cli': BELOW_NODES | {'nodes', 'launch'},
}
#: Folders that are parts of their own inside a part.
SUBPARTS = {'core': ('recognition', 'policy'), 'sim': ('teaching', 'ballbox')}


def _part(module: str) -> str | None:
    parts = module.split('.')
    if parts[0] != 'kroco_ros' or len(parts) < 2:
        return None
    if len(parts) > 2 and parts[2] in SUBPARTS.get(parts[1], ()):
        return f'{parts[1]}.{parts[2]}'
    return parts[1]


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every kroco_ros import in the file at `path`."""
    package = list(path.relative_to(PACKAGE.parent).parts[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = '.'.join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ''
            # `from kroco_ros import cli` imports the part cli (`__version__` no part).
            if mod == 'kroco_ros':
                out += [
                    (node.lineno, f'kroco_ros.{a.name}') for a in node.names if a.name in ALLOWED
                ]
            else:
                out.append((node.lineno, mod))
    return [(line, m) for line, m in out if m.startswith('kroco_ros')]


def _part_of(path: Path) -> str:
    rel = path.relative_to(PACKAGE).with_suffix('')
    return _part('.'.join(('kroco_ros', *rel.parts))) or '__init__'


MODULES = sorted(p for p in PACKAGE.rglob('*.py') if _part_of(p) != '__init__')


def test_every_part_has_a_layer():
    parts = {
        _part_of(p) for p in PACKAGE.glob('*') if p.suffix == '.py' or (p / '__init__.py').exists()
    }
    for part, subs in SUBPARTS.items():
        parts |= {f'{part}.{s}' for s in subs if (PACKAGE / part / s / '__init__.py').exists()}
    parts -= {'__init__'}
    assert parts == set(ALLOWED), 'a new part of kroco_ros needs its place in ALLOWED'


def test_each_mission_has_its_own_folders():
    for part, subs in SUBPARTS.items():
        for s in subs:
            assert (PACKAGE / part / s / '__init__.py').exists(), f'{part}/{s}/'


@pytest.mark.parametrize('path', MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down(path: Path):
    part = _part_of(path)
    upward = [
        f'line {line}: {mod}'
        for line, mod in _imports(path)
        if _part(mod) not in (None, part) and _part(mod) not in ALLOWED[part]
    ]
    assert not upward, f'{part} imports upwards: ' + '; '.join(upward)


def test_the_walk_sees_imports():
    # The walk must see lazy and relative imports, or the test above could pass vacuously.
    found = _imports(PACKAGE / 'bags' / 'offline.py')
    assert 'kroco_ros.core.recognition.classifier' in {m for _, m in found}  # inside label_bag
    assert any(m.startswith('kroco_ros.bags.') for _, m in found)  # `from .reader import`
    # And the parts are told apart by their folders.
    assert _part('kroco_ros.core.recognition.model') == 'core.recognition'
    assert _part('kroco_ros.core.samples') == 'core'
    assert _part('kroco_ros.sim.ballbox.task') == 'sim.ballbox'
    assert _part('kroco_ros.launch') == 'launch'


#: The executor knows only what a real robot would (issue 25): the skill instance, the
#: measured wrench and pose; never the simulator's scene or the scripted teacher's plans.
EXECUTOR = PACKAGE / 'core' / 'execution'
EXECUTOR_NEVER = ('kroco_ros.sim', 'pybullet', 'pybullet_data', 'pybullet_utils', 'rclpy')


def _all_imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in the file, third-party ones too."""
    out = _imports(path) if path.is_relative_to(PACKAGE) else []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.append((node.lineno, node.module))
    return out


@pytest.mark.parametrize(
    'path', sorted(EXECUTOR.rglob('*.py')), ids=lambda p: str(p.relative_to(PACKAGE))
)
def test_the_executor_never_imports_the_simulator(path: Path):
    bad = [
        f'line {line}: {mod}'
        for line, mod in _all_imports(path)
        if any(mod == n or mod.startswith(n + '.') for n in EXECUTOR_NEVER)
    ]
    assert not bad, 'the executor imports the simulator: ' + '; '.join(bad)


def test_the_executor_rule_sees_a_simulator_import(tmp_path):
    f = PACKAGE / 'core' / 'execution' / '__init__.py'
    assert f.exists(), 'the rule above must have files to check'
    probe = tmp_path / 'probe.py'
    probe.write_text('import pybullet as p\nfrom pybullet_utils import bullet_client\n')
    assert {m for _, m in _all_imports(probe)} >= {'pybullet', 'pybullet_utils'}
