"""Lint, format and types as tests, as the ROS 2 packages run flake8 and pep257 (issue 12):
the whole tree passes `ruff check` and `ruff format --check` with the settings in
ruff.toml, and mypy finds nothing in src/ with the settings in mypy.ini (about 13 s from a
cold cache on the 2-core machine at load 3, 1 s with the cache a run leaves, .mypy_cache/,
not in git)."""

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
