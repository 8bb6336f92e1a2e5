"""Layers point down: each part of kroco_ros imports only the parts below it.

Walks every module's syntax tree (imports inside functions too, relative ones resolved),
so a lazy upward import is caught as well as a top-level one.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / 'src' / 'kroco_ros'

# part -> the parts it may import (itself always allowed).
ALLOWED = {
    'core': set(),
    'messages': {'core'},
    'bags': {'core', 'messages'},
    'sim': {'core', 'messages', 'bags'},
    'nodes': {'core', 'messages', 'bags', 'sim'},
    'launch': {'core', 'messages', 'bags', 'sim', 'nodes'},
    'cli': {'core', 'messages', 'bags', 'sim', 'nodes', 'launch'},
}


def _part(module: str) -> str | None:
    parts = module.split('.')
    return parts[1] if parts[0] == 'kroco_ros' and len(parts) > 1 else None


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
    return path.relative_to(PACKAGE).parts[0].removesuffix('.py')


MODULES = sorted(p for p in PACKAGE.rglob('*.py') if _part_of(p) != '__init__')


def test_every_part_has_a_layer():
    parts = {
        _part_of(p) for p in PACKAGE.glob('*') if p.suffix == '.py' or (p / '__init__.py').exists()
    }
    parts -= {'__init__'}
    assert parts == set(ALLOWED), 'a new part of kroco_ros needs its place in ALLOWED'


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
