"""The house holds its shape: no module of src/ longer than a reader can hold in mind, and
no import circle, also none hidden by an import inside a function.

Imports are read from each module's syntax tree (every `import` and `from ... import`,
wherever it stands, relative ones resolved), as tests/lint/test_layers.py reads them.
`from package import name` counts as importing the module package.name when that is a
module, else the package itself.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / 'src'
PACKAGE = SRC / 'kroco_ros'
MAX_LINES = 450


def _module(path: Path, src: Path = SRC) -> str:
    parts = list(path.relative_to(src).with_suffix('').parts)
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


MODULES = {_module(p): p for p in sorted(PACKAGE.rglob('*.py'))}


def imports_of(path: Path, modules=MODULES, src: Path = SRC) -> set[str]:
    """The kroco_ros modules the file at `path` (under `src`) imports, anywhere in it."""
    name = _module(path, src)
    package = name.split('.') if path.name == '__init__.py' else name.split('.')[:-1]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = '.'.join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ''
            for a in node.names:
                sub = f'{mod}.{a.name}'
                out.add(sub if sub in modules else mod)
    return {m for m in out if m in modules and m != name}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_circle():
    graph = {m: imports_of(p) for m, p in MODULES.items()}
    assert _cycles(graph) == []


def test_the_cycle_finder_sees_a_circle_hidden_in_a_function(tmp_path):
    pkg = tmp_path / 'kroco_ros'
    pkg.mkdir()
    (pkg / '__init__.py').write_text('')
    (pkg / 'a.py').write_text('from . import b\n')
    (pkg / 'b.py').write_text('def f():\n    from .a import x\n')
    mods = {'kroco_ros', 'kroco_ros.a', 'kroco_ros.b'}
    graph = {f'kroco_ros.{n}': imports_of(pkg / f'{n}.py', mods, tmp_path) for n in 'ab'}
    assert graph == {'kroco_ros.a': {'kroco_ros.b'}, 'kroco_ros.b': {'kroco_ros.a'}}
    assert _cycles(graph) == [['kroco_ros.a', 'kroco_ros.b']]


@pytest.mark.parametrize('path', MODULES.values(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_is_too_long_to_hold_in_mind(path: Path):
    n = len(path.read_text().splitlines())
    assert n <= MAX_LINES, f'{n} lines: split it where it already divides'
