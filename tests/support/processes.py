"""Child processes for the process tier: the `kroco` command of this venv, and a child
whose output lines are collected as they come."""

from __future__ import annotations

import re
import subprocess
import sys
import threading
import time
from pathlib import Path

from conftest import ros_env

BIN = Path(sys.executable).parent  # this venv's executables


def executable(name: str) -> str:
    """The path of one of this venv's executables (`kroco`, `kroco-classifier`, ...)."""
    return str(BIN / name)


KROCO = executable('kroco')


def with_node_executables(tmp_dir: Path) -> dict[str, str]:
    """A child's environment whose PATH also finds the node executables setup.py names
    but this venv does not have yet (an editable install made before the node was added;
    `make setup` makes them): a shim each in `tmp_dir`, run by this interpreter. The
    launcher looks beside the interpreter first, then on PATH."""
    import os

    setup = Path(__file__).resolve().parents[2] / 'setup.py'
    env = ros_env()
    for name, module in re.findall(r"'(kroco-[a-z]+) = ([\w.]+):main'", setup.read_text()):
        if not (BIN / name).exists():
            shim = tmp_dir / name
            shim.write_text(f'#!{sys.executable}\nfrom {module} import main\nmain()\n')
            shim.chmod(0o755)
    env['PATH'] = f'{tmp_dir}{os.pathsep}{env.get("PATH", "")}'
    return env


#: A line the middleware (eProsima Fast DDS) logs on its own, e.g. under load when another
#: process holds a shared-memory port's lock: `2026-12-20 10:00:00.123 [RTPS_TRANSPORT_SHM
#: Error] Failed init_port ...`, in colour on a terminal. Not kroco_ros's output, and no
#: sign of what a test checks.
_DDS_LOG = re.compile(r'^\d{4}-\d{2}-\d{2} [\d:.]+ \[RTPS_[A-Z_]+ (Error|Warning)\]')
_COLOUR = re.compile(r'\x1b\[[0-9;]*m')


def own_lines(text: str) -> list[str]:
    """The non-empty lines of a child's output, less the middleware's own log lines."""
    return [line for line in text.strip().splitlines() if not _DDS_LOG.match(_COLOUR.sub('', line))]


class Proc:
    """A child process whose output lines are collected as they come."""

    def __init__(self, args, env=None, **kw):
        self.p = subprocess.Popen(
            args,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env or ros_env(),
            **kw,
        )
        self.lines = []
        self._t = threading.Thread(target=lambda: self.lines.extend(self.p.stdout), daemon=True)
        self._t.start()

    def wait_line(self, prefix, count=1, timeout=30.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            hits = [x for x in self.lines if x.startswith(prefix)]
            if len(hits) >= count:
                return hits[-1]
            if self.p.poll() is not None:
                break
            time.sleep(0.02)
        raise AssertionError(f'no {count}x {prefix!r} in {self.lines}')

    def finish(self, timeout=30.0):
        rc = self.p.wait(timeout=timeout)
        self._t.join(timeout=5)
        return rc

    def kill(self):
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait()
