"""Starting the graph's nodes as separate processes, keeping them up, stopping them all.

There is no `ros2 launch` in the pip wheels, so this is the project's own small
supervisor: each node is its own process (its own executable, `--ros-args` as usual),
every line it prints is prefixed with its name, and on Ctrl-C, SIGTERM or the end of
the graph the rest are stopped in order (SIGTERM, then SIGKILL), so no process is left
behind. The children also die with the launcher if it is killed outright (Linux
parent-death signal), and run in their own process group, so a Ctrl-C in the terminal
reaches only the launcher, which then stops them in order.

Supervision (`RestartPolicy`): a node that dies with a failure (a non-zero exit other
than 2, or a signal) is started again after a back-off that doubles from
`backoff_s` up to `max_backoff_s`, at most `max_restarts` times in a row (a node that
then stays up for `stable_s` starts a fresh count); each restart and the giving up are
said on the console. Not restarted: a node that ends with 0 (the simulated driver that
has taught all its skills) and one that exits with 2 (it refused its start-up setting,
e.g. a model file that does not load: restarting cannot help).

Hangs (`Heartbeat`): every rclpy node answers its standard parameter services
(rcl_interfaces ListParameters) from its own executor, so a node whose executor is stuck
(a callback that never returns, a stopped process) stops answering while its DDS
participant stays alive. The launcher asks each node once a second; a node that has
answered once and then stays silent for `hang_timeout_s` is killed and counts as a
failure, and so is one whose service has appeared but that has not answered within
`Heartbeat.STARTUP_S` (30 s) of the first question (a restart that never hears). No
contract change: the services exist on every node.
"""

from __future__ import annotations

import contextlib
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
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # rclpy is imported where the watcher starts, not by the launcher
    from rclpy.client import Client
    from rclpy.task import Future

NODE_EXECUTABLES = {
    'driver': 'kroco-driver',
    'segmenter': 'kroco-segmenter',
    'classifier': 'kroco-classifier',
    'policy': 'kroco-policy',
    'conditioner': 'kroco-conditioner',
    'foxglove': 'kroco-foxglove',
    'executor': 'kroco-executor',
}


#: The ROS node name of each executable (its parameter services are the heartbeat): its
#: executable's name with underscores (kroco-driver: kroco_driver).
NODE_NAMES = {name: exe.replace('-', '_') for name, exe in NODE_EXECUTABLES.items()}
#: Exit code of a node that refused its start-up setting (nodes/runner.py): not restarted.
EXIT_BAD_SETTING = 2


@dataclass
class NodeSpec:
    name: str  # short name used as the log prefix
    executable: str
    ros_args: list[str] = field(default_factory=list)
    node_name: str = ''  # ROS node name, for the heartbeat ('' = no heartbeat)


@dataclass
class RestartPolicy:
    max_restarts: int = 5  # in a row, per node; 0 = never restart
    backoff_s: float = 0.5  # first delay, doubled after each restart
    max_backoff_s: float = 8.0
    stable_s: float = 60.0  # up this long: the count starts afresh

    def delay(self, restarts_so_far: int) -> float:
        return min(self.max_backoff_s, self.backoff_s * 2.0**restarts_so_far)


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
    with contextlib.suppress(OSError):
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGKILL)


def node_env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['PYTHONUNBUFFERED'] = '1'
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    env.setdefault('RCUTILS_CONSOLE_OUTPUT_FORMAT', '[{severity}] {message}')
    return env


class Launcher:
    """Runs NodeSpecs as child processes; `supervise()` keeps them up, `stop()` ends them."""

    def __init__(
        self,
        specs: list[NodeSpec],
        out=None,
        env: dict[str, str] | None = None,
        policy: RestartPolicy | None = None,
        hang_timeout_s: float = 0.0,
    ):
        self.specs = specs
        self.out = out or sys.stdout
        self.env = env or node_env()
        self.policy = policy or RestartPolicy(max_restarts=0)
        self.hang_timeout_s = hang_timeout_s
        self.procs: dict[str, subprocess.Popen] = {}
        self.restarts: dict[str, int] = {}  # total restarts per node, for the report
        self._in_row: dict[str, int] = {}
        self._started_at: dict[str, float] = {}
        self._threads: list[threading.Thread] = []
        self._print_lock = threading.Lock()
        self._spawn_lock = threading.Lock()
        self._stopping = False
        self._heartbeat: Heartbeat | None = None
        width = max(len(s.name) for s in specs) if specs else 0
        self._prefix = {s.name: f'[{s.name}]'.ljust(width + 2) + ' ' for s in specs}

    def start(self, stop: threading.Event | None = None) -> None:
        """Start every node (none after `stop` is set: a Ctrl-C during start-up)."""
        for spec in self.specs:
            if stop is not None and stop.is_set():
                return
            self._spawn(spec)
        if self.hang_timeout_s > 0 and not (stop is not None and stop.is_set()):
            self._heartbeat = Heartbeat(self, self.hang_timeout_s)

    def _spawn(self, spec: NodeSpec) -> None:
        cmd = [find_executable(spec.executable)]
        if spec.ros_args:
            cmd += ['--ros-args', *spec.ros_args]
        with self._spawn_lock:
            if self._stopping:
                return
            proc = subprocess.Popen(
                cmd,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                env=self.env,
                preexec_fn=_die_with_parent,
                process_group=0,  # the terminal's Ctrl-C is the launcher's to pass on
                text=True,
                bufsize=1,
            )
            self.procs[spec.name] = proc
            self._started_at[spec.name] = time.monotonic()
        t = threading.Thread(target=self._pump, args=(spec.name, proc), daemon=True)
        t.start()
        self._threads.append(t)

    def say(self, line: str) -> None:
        with self._print_lock:
            print(line, file=self.out, flush=True)

    def _pump(self, name: str, proc: subprocess.Popen) -> None:
        assert proc.stdout is not None  # started with stdout=PIPE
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

    def supervise(self, stop: threading.Event, poll_s: float = 0.1) -> dict[str, int]:
        """Keep the graph up until `stop` is set or a node ends for good (exit 0 or 2, or
        restarts exhausted); returns those nodes with their exit codes ({} on `stop`)."""
        pending: dict[str, float] = {}  # node -> when to start it again
        by_name = {s.name: s for s in self.specs}
        while not stop.is_set():
            now = time.monotonic()
            for name, at in list(pending.items()):
                if now >= at:
                    del pending[name]
                    self._spawn(by_name[name])
            for name, code in self.exited().items():
                if name in pending:
                    continue
                if code in (0, EXIT_BAD_SETTING) or self.policy.max_restarts <= 0:
                    return {name: code}
                if now - self._started_at.get(name, now) >= self.policy.stable_s:
                    self._in_row[name] = 0
                n = self._in_row.get(name, 0)
                if n >= self.policy.max_restarts:
                    self.say(
                        f'[kroco] {name} exited with {code} after {n} restarts in a row; giving up'
                    )
                    return {name: code}
                delay = self.policy.delay(n)
                self._in_row[name] = n + 1
                self.restarts[name] = self.restarts.get(name, 0) + 1
                self.say(
                    f'[kroco] {name} exited with {code}; restarting it in {delay:g} s '
                    f'(restart {n + 1} of at most {self.policy.max_restarts} in a row)'
                )
                if self._heartbeat is not None:
                    self._heartbeat.forget(name)
                pending[name] = now + delay
            stop.wait(poll_s)
        return {}

    def kill_hung(self, name: str, silent_s: float) -> None:
        proc = self.procs.get(name)
        if proc is None or proc.poll() is not None:
            return
        self.say(
            f'[kroco] {name} has not answered its heartbeat (parameter service) for '
            f'{silent_s:.0f} s: it hangs; killing it'
        )
        with contextlib.suppress(ProcessLookupError):
            proc.kill()

    def stop(self, timeout_s: float = 8.0) -> dict[str, int]:
        """Stop every child still running; returns all exit codes.

        SIGTERM first: rclpy turns it into a clean shutdown once the node is up, and a node
        still importing ends at once without a traceback (a SIGINT there would print a
        KeyboardInterrupt); SIGKILL for any that does not end in time."""
        with self._spawn_lock:
            self._stopping = True
        if self._heartbeat is not None:
            self._heartbeat.close()
        for sig, wait in ((signal.SIGTERM, timeout_s), (signal.SIGKILL, 3.0)):
            alive = [p for p in self.procs.values() if p.poll() is None]
            if not alive:
                break
            for p in alive:
                with contextlib.suppress(ProcessLookupError):
                    p.send_signal(sig)
            deadline = time.monotonic() + wait
            for p in alive:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.wait(timeout=max(0.0, deadline - time.monotonic()))
        for t in self._threads:
            t.join(timeout=2.0)
        return {n: p.returncode for n, p in self.procs.items()}


class Heartbeat:
    """Asks every node's ListParameters service once a second, in a thread with its own
    rclpy context; tells the launcher about a node silent for `timeout_s` (see the module
    doc). A node whose service has appeared but that has not answered yet is given
    `startup_s` (at least `timeout_s`) from the first question: a slow start-up is no
    hang, but a node that never answers at all is one.

    That second case is real: with Fast DDS 2.14 (Jazzy) a node restarted after a SIGKILL
    can stay deaf to participants that outlived the killed one (the shared-memory port
    of the same number is made anew while they still write to the old one; Fast-DDS
    issues #5053, PR #4728). Measured here: in 8 of 78 runs of
    `tests/processes/test_classifier_node_kill.py` the sixth restart of the classifier never
    received a window from the long-lived peer; a new participant joining healed it
    within 3 s. Killing and restarting such a node is that cure."""

    #: How long a node whose parameter service has appeared may take to answer first [s].
    STARTUP_S = 30.0
    #: A question unanswered this long is asked again [s]: one sent before the node's
    #: service reader matched is never delivered (volatile), and must not count as silence.
    #: Earlier questions stay open (a busy node's late answer counts), up to MAX_OPEN.
    ASK_AGAIN_S = 3.0
    MAX_OPEN = 10

    def __init__(
        self,
        launcher: Launcher,
        timeout_s: float,
        period_s: float = 1.0,
        startup_s: float | None = None,
        ask_again_s: float | None = None,
    ):
        import rclpy

        from kroco_ros.nodes.runner import SpinThread

        self.launcher = launcher
        self.timeout_s = timeout_s
        self.startup_s = max(timeout_s, self.STARTUP_S if startup_s is None else startup_s)
        self.ask_again_s = self.ASK_AGAIN_S if ask_again_s is None else ask_again_s
        self._spin = SpinThread()
        self._node = rclpy.create_node(f'kroco_launch_{os.getpid()}', context=self._spin.context)
        self._clients: dict[str, Client] = {}
        self._last: dict[str, float] = {}  # node -> last answer (monotonic)
        self._first: dict[str, float] = {}  # node -> first question, until it answers
        self._pending: dict[str, list[tuple[Future, float]]] = {}  # node -> open (question, sent)
        self._lock = threading.Lock()
        self.errors = 0  # ticks that raised
        self._node.create_timer(period_s, self._tick)
        self._spin.start(self._node)

    def last_answer(self, name: str) -> float | None:
        """When the node last answered (time.monotonic), None if it has not yet."""
        with self._lock:
            return self._last.get(name)

    def forget(self, name: str) -> None:
        """A restarted node is watched afresh: given `startup_s` to answer again."""
        with self._lock:
            self._last.pop(name, None)
            self._first.pop(name, None)
            pending = self._pending.pop(name, [])
        self._drop(name, pending)

    def _drop(self, name: str, questions: list[tuple[Future, float]]) -> None:
        # Outside self._lock: cancelling runs the done callback, which takes it.
        client = self._clients.get(name)
        for fut, _ in questions:
            fut.cancel()
            if client is not None:
                client.remove_pending_request(fut)

    def _tick(self) -> None:
        # An exception out of a timer callback ends the executor's spin, and with it every
        # later heartbeat: a node that hangs afterwards would never be noticed. One bad
        # tick is said once and the next one tries again.
        try:
            self._ask_all()
        except Exception as e:
            self.errors += 1
            if self.errors == 1:
                self.launcher.say(f'[kroco] heartbeat: {type(e).__name__}: {e}; carrying on')

    def _ask_all(self) -> None:
        from rcl_interfaces.srv import ListParameters

        now = time.monotonic()
        for spec in self.launcher.specs:
            name = spec.name
            proc = self.launcher.procs.get(name)
            if not spec.node_name or proc is None or proc.poll() is not None:
                continue
            client = self._clients.get(name)
            if client is None:
                client = self._node.create_client(
                    ListParameters, f'/{spec.node_name}/list_parameters'
                )
                self._clients[name] = client
            with self._lock:
                last, first = self._last.get(name), self._first.get(name)
                open_ = self._pending.get(name, [])
                newest = open_[-1][1] if open_ else None
            # Silent since its last answer, or since the first question if it never answered.
            since, allowed = (last, self.timeout_s) if last is not None else (first, self.startup_s)
            if since is not None and now - since > allowed:
                self.forget(name)
                self.launcher.kill_hung(name, now - since)
                continue
            if newest is not None and now - newest < self.ask_again_s:
                continue
            if not client.service_is_ready():
                continue
            fut = client.call_async(ListParameters.Request(prefixes=['kroco_heartbeat'], depth=1))
            with self._lock:
                questions = self._pending.setdefault(name, [])
                questions.append((fut, now))
                oldest = questions[: -self.MAX_OPEN]
                del questions[: -self.MAX_OPEN]
                self._first.setdefault(name, now)
            self._drop(name, oldest)
            fut.add_done_callback(lambda f, n=name: self._answered(n, f))

    def _answered(self, name: str, fut: Future) -> None:
        others: list[tuple[Future, float]] = []
        with self._lock:
            questions = self._pending.get(name, [])
            if fut.cancelled() or not any(f is fut for f, _ in questions):
                return  # dropped, or the node's earlier run
            self._last[name] = time.monotonic()
            self._first.pop(name, None)
            others = [q for q in questions if q[0] is not fut]
            del self._pending[name]
        self._drop(name, others)  # answered: the other open questions are moot

    def close(self) -> None:
        self._spin.close()


def graph_specs(
    params_file: str | None,
    extra: dict[str, list[str]] | None = None,
    nodes: tuple[str, ...] = ('driver', 'segmenter', 'classifier'),
    namespace: str = '',
) -> list[NodeSpec]:
    """The nodes' specs; `namespace` must match the nodes' `__ns` remapping, since the
    heartbeat asks each node's parameter service by its full name."""
    ns = namespace.strip('/')
    specs = []
    for name in nodes:
        args = ['--params-file', params_file] if params_file else []
        args += (extra or {}).get(name, [])
        full = f'{ns}/{NODE_NAMES[name]}' if ns else NODE_NAMES[name]
        specs.append(NodeSpec(name, NODE_EXECUTABLES[name], args, full))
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
