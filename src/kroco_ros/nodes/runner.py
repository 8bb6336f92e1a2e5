"""The one `main` every node shares: init, spin, stop cleanly, report, exit code.

Ctrl-C and SIGTERM (rclpy turns both into a shutdown) are a normal end, exit 0. A bad
start-up setting (an unknown skill, a model that does not load) is one readable line
and exit 2, not a traceback.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

N = TypeVar('N', bound=Node)


def run_node(
    prog: str,
    make_node: Callable[[], N],
    *,
    args=None,
    spin: Callable[[N], None] = rclpy.spin,
    startup_errors: tuple[type[Exception], ...] = (ValueError,),
) -> None:
    rclpy.init(args=args)
    sys.unraisablehook = _quiet_after_shutdown(sys.unraisablehook)
    node = None
    code = 0
    try:
        node = make_node()
        spin(node)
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


def _quiet_after_shutdown(default):
    """An unraisable-exception hook that stays silent once rclpy is shut down: a SIGTERM
    that lands while `rclpy.spin` builds its executor leaves a half-made executor whose
    `__del__` complains (AttributeError `_sigint_gc`, rclpy 7.1); that is the normal stop
    during start-up, not something to print as a traceback."""

    def hook(unraisable):
        if rclpy.ok():
            default(unraisable)

    return hook
