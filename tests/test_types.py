"""Types as a test, beside lint (tests/test_lint.py; issue 12 item 6): mypy finds nothing in
src/ with the settings in mypy.ini. About 13 s from a cold cache on the 2-core machine
at load 3, 1 s with the cache a run leaves (.mypy_cache/, not in git)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

TOP = Path(__file__).resolve().parents[1]


def _mypy() -> str:
    exe = Path(sys.executable).parent / 'mypy'
    found = str(exe) if exe.exists() else shutil.which('mypy')
    if found is None:
        pytest.fail('mypy is not installed: run make setup (requirements.txt pins it)')
    return found


def test_mypy_finds_nothing():
    # The files to check come from mypy.ini, so a bare `mypy` at the top checks the same.
    r = subprocess.run([_mypy()], cwd=TOP, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'Success: no issues found' in r.stdout, r.stdout
