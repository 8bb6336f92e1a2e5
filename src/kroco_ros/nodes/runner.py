"""The one `main` every node shares: init, spin, stop cleanly, report, exit code.

Ctrl-C and SIGTERM (rclpy turns both into a shutdown) are a normal end, exit 0, also for
a node that receives nothing at the time: its executor wakes every STOP_CHECK_S to see a
shut context (`wake_to_stop`: rclpy's own wake-up can come before the shutdown and be
lost). A bad start-up setting (an unknown skill, a model that does not load, a parameter
out of its range) is one readable line and exit 2, not a traceback; so are arguments that
rclpy cannot parse (a `--params-file` that is no YAML or does not exist, a broken `-p`
rule): rcl's own log line about them is held back, and the line names the file and what
the parser said. A node whose spin ends by itself, its work done (kroco-executor at the
end of its program), exits with its `exit_code`.

Final reports: a node's `close()` does its clean-up and logs what it did (messages
received, windows published, corrections stored, ...) at INFO through `report_logger`,
the logger named `<node's logger>.report` (`kroco_classifier.report`, or
`left.kroco_classifier.report` in namespace /left). ROS 2 sets its level like any
logger's: `--ros-args --log-level warn --log-level kroco_classifier.report:=info` shows
warnings and the report only, which is what `kroco demo` does. The report goes to the
console (and ROS's log files), not to /rosout: after Ctrl-C or SIGTERM the context is shut
and /rosout has no publisher any more.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import threading
from collections.abc import Callable
from typing import TypeVar

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

N = TypeVar('N', bound=Node)

#: The child of a node's logger its final report goes through (`report_logger`).
REPORT_LOGGER = 'report'
#: How often a node's executor wakes to see whether its context was shut (`wake_to_stop`).
STOP_CHECK_S = 0.25


def report_logger(node: Node):
    """The logger of `node`'s final report: `<node's logger>.report`, console only (above)."""
    return get_logger(f'{node.get_logger().name}.{REPORT_LOGGER}')


def report_logger_name(node_name: str, namespace: str = '') -> str:
    """The report logger's name of the node `node_name` in `namespace` (as rclpy names a
    node's logger: the namespace's parts and the name, joined by dots)."""
    return '.'.join([*(p for p in namespace.split('/') if p), node_name, REPORT_LOGGER])


def run_node(
    prog: str,
    make_node: Callable[[], N],
    *,
    args=None,
    spin: Callable[[N], None] = rclpy.spin,
    startup_errors: tuple[type[Exception], ...] = (ValueError,),
) -> None:
    _init(prog, args)
    sys.unraisablehook = _quiet_after_shutdown(sys.unraisablehook)
    node = None
    code = 0
    try:
        node = make_node()
        wake_to_stop(node)
        spin(node)
        code = int(getattr(node, 'exit_code', 0))  # a node that ended its own work
    except startup_errors as e:
        print(f'{prog}: error: {e}', flush=True)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # A SIGTERM or Ctrl-C while the node was being made shut its context under it
        # (RCLError "context is invalid"): a normal stop during start-up, not a failure.
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()  # the node's own clean-up and closing report
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    raise SystemExit(code)


def spin_events(node: Node, until: Callable[[], bool] = lambda: False) -> None:
    """Spin `node` on rclpy's EventsExecutor, `spin_once` in a loop until its context is
    shut or `until()` (docs/ros_wheels.md). For the nodes that take the sensor topics at 1 kHz as raw
    CDR (segmenter, conditioner): about a third of the SingleThreadedExecutor's CPU per
    message, which is most of what such a node costs (docs/performance.md). It runs the
    callbacks in the order the messages arrived, across subscriptions."""
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        while node.context.ok() and not until():
            executor.spin_once(timeout_sec=STOP_CHECK_S)
    finally:
        executor.shutdown()


def _init(prog: str, args) -> None:
    """rclpy.init, or one line and exit 2 for command-line arguments it cannot parse."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    failure = None
    with _stderr_held() as held:
        try:
            rclpy.init(args=args)
        except _rclpy.RCLError as e:
            failure = e
    if failure is None:
        sys.stderr.write(held[0])  # whatever rcl said on a good start
        return
    print(f'{prog}: error: {init_error(str(failure))}', flush=True)
    raise SystemExit(2)


def init_error(message: str) -> str:
    """rcl's reason for refusing the arguments as one line for a user: the file it could
    not parse and what the parser said (PyYAML's words where it fails too: they say where)."""
    text = re.sub(r', at \S+:\d+', '', message).removeprefix('failed to initialize rcl: ')
    found = re.match(r"Couldn't parse params file: '--params-file (.*)'\. Error: (.*)", text)
    if found is None:
        return f'--ros-args: {text}'
    path, reason = found.groups()
    if not os.path.isfile(path):
        return f'params file {path}: no such file'
    import yaml

    from kroco_ros.core.validation import yaml_problem

    try:
        with open(path, encoding='utf-8') as f:
            yaml.safe_load(f)
    except (OSError, UnicodeDecodeError) as e:
        return f'params file {path}: cannot be read ({e})'
    except yaml.YAMLError as e:
        return f'params file {path} is not YAML: {yaml_problem(e)}'
    return f'params file {path} is no ROS parameter file: {reason}'


@contextlib.contextmanager
def _stderr_held():
    """Everything written to file descriptor 2 meanwhile (rcl logs there, not through
    sys.stderr) kept back; `held[0]` is it afterwards."""
    held: list[str] = []
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no standard error at all: nothing to hold back
        yield ['']
        return
    try:
        with tempfile.TemporaryFile() as tmp:
            os.dup2(tmp.fileno(), 2)
            try:
                yield held
            finally:
                sys.stderr.flush()
                os.dup2(saved, 2)
                tmp.seek(0)
                held.append(tmp.read().decode(errors='replace'))
    finally:
        os.close(saved)


def wake_to_stop(node: Node, period_s: float = STOP_CHECK_S) -> None:
    """Make `node`'s executor notice a shut context within `period_s`, traffic or not.

    On SIGTERM or Ctrl-C, rclpy's signal thread first wakes the executors (a guard
    condition) and only then shuts the context (rcl_shutdown, which wakes nothing). An
    executor that runs in between, as on a busy machine, finds the context still up, takes
    the wake for nothing and waits again, with no timeout in `rclpy.spin`. A node that then
    receives nothing (the segmenter once the driver has ended, at the end of `kroco demo`)
    waits for ever: the launcher SIGKILLs it and its final report is lost. A timer of its
    own wakes it to see the shut context (ExternalShutdownException, a normal end)."""
    node.create_timer(period_s, _no_op)


def _no_op() -> None:
    pass


def _quiet_after_shutdown(default):
    """An unraisable-exception hook that stays silent once rclpy is shut down: a SIGTERM
    that lands while `rclpy.spin` builds its executor leaves a half-made executor whose
    `__del__` complains (AttributeError `_sigint_gc`, rclpy 7.1); that is the normal stop
    during start-up, not something to print as a traceback."""

    def hook(unraisable):
        if rclpy.ok():
            default(unraisable)

    return hook


class SpinThread:
    """A context of its own whose executor spins in a daemon thread, for a node that runs
    beside a process's main work (the launcher's heartbeat and watcher, the soak's probe).
    rclpy's signal handlers stay off: the process's own Ctrl-C handling stays in charge.
    Make the nodes with `context=`, `start` them, `close` at the end."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.executor = SingleThreadedExecutor(context=self.context)
        self._nodes: list[Node] = []
        self._thread = threading.Thread(target=self._spin, daemon=True)

    def start(self, *nodes: Node) -> None:
        for node in nodes:
            self.executor.add_node(node)
            self._nodes.append(node)
        self._thread.start()

    def _spin(self) -> None:
        with contextlib.suppress(ExternalShutdownException, RuntimeError):
            self.executor.spin()

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.executor.shutdown(timeout_sec=2.0)
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for node in self._nodes:
            with contextlib.suppress(Exception):
                node.destroy_node()
        self.context.try_shutdown()


#: SCHED_FIFO priority of a node's control thread where the machine allows it (the
#: driver's simulation, the executor's loop; 1-99; low: above every ordinary process,
#: below the kernel's own real-time threads).
FIFO_PRIORITY = 10


def realtime_priority() -> str:
    """Put the calling thread on SCHED_FIFO (Linux: pid 0 is the calling thread); what
    it got, for the log. Refused (no CAP_SYS_NICE, RLIMIT_RTPRIO 0, not Linux): as it
    was, an ordinary thread that keeps its clock by sleeping to each period."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
    except (AttributeError, OSError) as e:
        return f'ordinary priority (SCHED_FIFO refused: {e})'
    return f'SCHED_FIFO priority {FIFO_PRIORITY}'
