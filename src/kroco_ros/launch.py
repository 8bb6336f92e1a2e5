"""Starting the graph's nodes as separate processes and stopping them all again.

There is no `ros2 launch` in the pip wheels, so this is the project's own small
supervisor: each node is its own process (its own executable, `--ros-args` as usual),
every line it prints is prefixed with its name, and on Ctrl-C, SIGTERM or the end of
any node the rest are stopped in order (SIGINT, then SIGTERM, then SIGKILL), so no
process is left behind. The children also die with the launcher if it is killed
outright (Linux parent-death signal).
"""

from __future__ import annotations

import ctypes
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

NODE_EXECUTABLES = {
    'driver': 'kroco-driver',
    'segmenter': 'kroco-segmenter',
    'classifier': 'kroco-classifier',
}


@dataclass
class NodeSpec:
    name: str  # short name used as the log prefix
    executable: str
    ros_args: list[str] = field(default_factory=list)


def find_executable(name: str) -> str:
    """The executable next to this interpreter (the venv's bin), else on PATH."""
    here = Path(sys.executable).parent / name
    if here.exists():
        return str(here)
    found = shutil.which(name)
    if not found:
        raise FileNotFoundError(
            f'{name} not found next to {sys.executable} nor on PATH; '
            'is kroco_ros installed (make setup)?'
        )
    return found


def _die_with_parent() -> None:
    # PR_SET_PDEATHSIG = 1: the child is killed when the launcher dies, even by SIGKILL.
    # SIGKILL, not SIGTERM: a node that is still starting up can miss a SIGTERM (rclpy's
    # handler shuts a context that is not spinning yet), and an orphan is worse than a
    # node that skips its clean-up after its launcher was killed outright. The ordinary
    # stop (Ctrl-C, SIGTERM to the launcher) is graceful: see Launcher.stop().
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGKILL)
    except OSError:
        pass


def node_env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['PYTHONUNBUFFERED'] = '1'
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    env.setdefault('RCUTILS_CONSOLE_OUTPUT_FORMAT', '[{severity}] {message}')
    return env


class Launcher:
    """Runs NodeSpecs as child processes; `stop()` ends them all."""

    def __init__(self, specs: list[NodeSpec], out=None, env: dict[str, str] | None = None):
        self.specs = specs
        self.out = out or sys.stdout
        self.env = env or node_env()
        self.procs: dict[str, subprocess.Popen] = {}
        self._threads: list[threading.Thread] = []
        self._print_lock = threading.Lock()
        width = max(len(s.name) for s in specs) if specs else 0
        self._prefix = {s.name: f'[{s.name}]'.ljust(width + 2) + ' ' for s in specs}

    def start(self) -> None:
        for spec in self.specs:
            cmd = [find_executable(spec.executable)]
            if spec.ros_args:
                cmd += ['--ros-args', *spec.ros_args]
            proc = subprocess.Popen(
                cmd,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                env=self.env,
                preexec_fn=_die_with_parent,
                text=True,
                bufsize=1,
            )
            self.procs[spec.name] = proc
            t = threading.Thread(target=self._pump, args=(spec.name, proc), daemon=True)
            t.start()
            self._threads.append(t)

    def say(self, line: str) -> None:
        with self._print_lock:
            print(line, file=self.out, flush=True)

    def _pump(self, name: str, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            self.say(self._prefix[name] + line.rstrip('\n'))

    def exited(self) -> dict[str, int]:
        """Nodes that have ended, with their exit codes."""
        return {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}

    def wait_any(self, stop: threading.Event, poll_s: float = 0.1) -> dict[str, int]:
        while not stop.is_set():
            done = self.exited()
            if done:
                return done
            time.sleep(poll_s)
        return {}

    def stop(self, timeout_s: float = 8.0) -> dict[str, int]:
        """Stop every child still running; returns all exit codes."""
        for sig, wait in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            alive = [p for p in self.procs.values() if p.poll() is None]
            if not alive:
                break
            for p in alive:
                try:
                    p.send_signal(sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait
            for p in alive:
                try:
                    p.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        for t in self._threads:
            t.join(timeout=2.0)
        return {n: p.returncode for n, p in self.procs.items()}


def graph_specs(
    params_file: str | None,
    extra: dict[str, list[str]] | None = None,
    nodes: tuple[str, ...] = ('driver', 'segmenter', 'classifier'),
) -> list[NodeSpec]:
    specs = []
    for name in nodes:
        args = ['--params-file', params_file] if params_file else []
        args += (extra or {}).get(name, [])
        specs.append(NodeSpec(name, NODE_EXECUTABLES[name], args))
    return specs


class StopOnSignal:
    """Turns SIGINT/SIGTERM into an Event (restoring the old handlers on exit)."""

    def __init__(self):
        self.event = threading.Event()
        self.signal = None

    def __enter__(self):
        self._old = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def _handle(self, signum, frame):
        self.signal = signum
        self.event.set()

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)
        return False
