"""`kroco watch`: print skill labels beside the truth from a running graph."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        '--duration', type=float, metavar='S', help='stop after S seconds (default: until Ctrl-C)'
    )


def run(args) -> int:
    import sys
    import threading

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from kroco_ros.launch import StopOnSignal
    from kroco_ros.nodes.watch import StatusLine, Watcher

    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    # On a terminal the skill so far is rewritten in place; in a log, a line per change.
    line = StatusLine() if sys.stdout.isatty() else None
    node = Watcher(
        context=ctx,
        say=print if line is None else line.say,
        status=None if line is None else line.show,
    )
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    with StopOnSignal() as stop:
        stop.event.wait(args.duration)
    summary = node.finish().summary()
    if line is not None:
        line.show('')
    print(summary)
    executor.shutdown(timeout_sec=2.0)
    thread.join(timeout=2.0)
    node.destroy_node()
    ctx.try_shutdown()
    return 0
