"""`kroco console`: the teaching console (see kroco_ros.nodes.console)."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        '--low',
        type=float,
        default=None,
        metavar='P',
        help='mark labels below this confidence (default 0.6)',
    )
    p.add_argument('--namespace', default='', help='ROS namespace of the graph')


def run(args) -> int:
    from kroco_ros.nodes.console import LOW_CONFIDENCE, ConsoleApp, RosBridge

    bridges: list[RosBridge] = []  # made once the app runs, closed when it ends
    app = ConsoleApp(
        send=lambda w, s: bridges[0].send(w, s),
        low_confidence=LOW_CONFIDENCE if args.low is None else args.low,
        on_ready=lambda a: bridges.append(RosBridge(a, namespace=args.namespace)),
    )
    try:
        app.run()
    finally:
        for b in bridges:
            b.close()
    return 0
