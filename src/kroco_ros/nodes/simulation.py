"""The simulation's own thread, for the driver's two scenes (teaching, ball in box).

PyBullet steps in real time on this thread while the node's executor spins on the main
one. A simulation that crashes is logged as an error instead of leaving a silent, live
node (unless the node's context is shut already: a publish after Ctrl-C or SIGTERM fails,
a normal stop), and `done` is set however it ends, so a driver with `exit_when_done` stops.
"""

from __future__ import annotations

import threading
from collections.abc import Callable


class SimulationThread(threading.Thread):
    """Runs `body` once for `node` (which has a `done` event); `stopping` asks it to end,
    `stop()` asks and waits."""

    def __init__(self, name: str, body: Callable[[], None], node):
        super().__init__(name=name, daemon=True)
        self.stopping = threading.Event()
        self._body, self._node = body, node

    def run(self) -> None:
        try:
            self._body()
        except Exception as e:  # a crashed simulation must not leave a silent, live node
            if self._node.context.ok():
                self._node.get_logger().error(f'simulation stopped: {type(e).__name__}: {e}')
        finally:
            self._node.done.set()

    def stop(self, timeout_s: float = 5.0) -> None:
        self.stopping.set()
        self.join(timeout=timeout_s)
