"""`kroco console`: the teaching console (see kroco_ros.nodes.console)."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        '--low',
        type=float,
        default=None,
        metavar='P',
        help=(
            "labels below this confidence are questions (default: the model's own "
            'threshold, from the classifier; 0.6 until it answers)'
        ),
    )
    p.add_argument('--namespace', default='', help='ROS namespace of the graph')


def run(args) -> int:
    from kroco_ros.nodes.console import ConsoleApp, RosBridge

    bridges: list[RosBridge] = []  # made once the app runs, closed when it ends
    app = ConsoleApp(
        send=lambda w, s: bridges[0].send(w, s),
        low_confidence=args.low,
        on_ready=lambda a: bridges.append(RosBridge(a, namespace=args.namespace)),
    )
    try:
        app.run()
    finally:
        for b in bridges:
            b.close()
    return 0
