"""Lint and format as tests, as the ROS 2 packages run flake8 and pep257 (issue 12): the
whole tree passes `ruff check` and `ruff format --check` with the settings in ruff.toml."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

TOP = Path(__file__).resolve().parents[1]


def _ruff() -> str:
    exe = Path(sys.executable).parent / 'ruff'
    found = str(exe) if exe.exists() else shutil.which('ruff')
    if found is None:
        pytest.fail('ruff is not installed: run make setup (requirements.txt pins it)')
    return found


@pytest.mark.parametrize('args', [['check', '--no-cache'], ['format', '--check', '--no-cache']])
def test_ruff_finds_nothing(args):
    r = subprocess.run([_ruff(), *args, '.'], cwd=TOP, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
