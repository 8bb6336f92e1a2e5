"""Lint, format and types as tests, as the ROS 2 packages run flake8 and pep257 (issue 12):
the whole tree passes `ruff check` and `ruff format --check` with the settings in
ruff.toml, and mypy finds nothing in src/ with the settings in mypy.ini (about 13 s from a
cold cache on the 2-core machine at load 3, 1 s with the cache a run leaves, .mypy_cache/,
not in git). pylint's duplicate-code check (pylintrc: 6 similar lines and up) finds no
code written twice in src/ (issue 18; about 13 s, it parses every module)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

TOP = Path(__file__).resolve().parents[2]


def _tool(name: str) -> str:
    exe = Path(sys.executable).parent / name
    found = str(exe) if exe.exists() else shutil.which(name)
    if found is None:
        pytest.fail(f'{name} is not installed: run make setup (requirements.txt pins it)')
    return found


@pytest.mark.parametrize('args', [['check', '--no-cache'], ['format', '--check', '--no-cache']])
def test_ruff_finds_nothing(args):
    r = subprocess.run([_tool('ruff'), *args, '.'], cwd=TOP, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_mypy_finds_nothing():
    # The files to check come from mypy.ini, so a bare `mypy` at the top checks the same.
    r = subprocess.run([_tool('mypy')], cwd=TOP, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'Success: no issues found' in r.stdout, r.stdout


def _pylint(*paths) -> subprocess.CompletedProcess:
    rc = str(TOP / 'pylintrc')
    return subprocess.run(
        [_tool('pylint'), f'--rcfile={rc}', *map(str, paths)],
        cwd=TOP,
        capture_output=True,
        text=True,
    )


def test_pylint_finds_no_duplicate_code():
    r = _pylint('src/kroco_ros')
    assert r.returncode == 0 and 'R0801' not in r.stdout, r.stdout + r.stderr


def test_the_duplicate_check_sees_a_copy(tmp_path):
    # Six lines written twice must be found, or the test above could pass vacuously.
    body = ''.join(f'    x{i} = a * {i} + b\n' for i in range(6)) + '    return x5\n'
    for name in ('one', 'two'):
        (tmp_path / f'{name}.py').write_text(f'def {name}(a, b):\n{body}')
    r = _pylint(tmp_path / 'one.py', tmp_path / 'two.py')
    assert 'R0801' in r.stdout and 'Similar lines in 2 files' in r.stdout, r.stdout + r.stderr
