"""`kroco console`: the teaching console (see kroco_ros.nodes.console); with `--web`,
served to a browser (kroco_ros.nodes.console_web)."""

from __future__ import annotations

import argparse

#: Where `--web` serves by default.
WEB_HOST, WEB_PORT = '127.0.0.1', 8000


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
    web = p.add_argument_group('in a browser')
    web.add_argument(
        '--web',
        action='store_true',
        help='serve the console to a browser (a tablet beside the robot) instead of this terminal',
    )
    web.add_argument(
        '--host',
        default=None,
        help=f'address to serve on (default {WEB_HOST}; 0.0.0.0 for a tablet: needs a token)',
    )
    web.add_argument(
        '--port', type=int, default=None, help=f'TCP port (default {WEB_PORT}; 0: any free one)'
    )
    web.add_argument(
        '--token',
        default=None,
        help=(
            'what every page must carry (?token=... in the URL printed at start-up); '
            'beyond loopback a random one unless given'
        ),
    )


def run(args) -> int:
    from kroco_ros.cli import CliError

    if not args.web:
        if args.host is not None or args.port is not None or args.token is not None:
            raise CliError('--host, --port and --token are options of --web')
        return _run_terminal(args)
    port = WEB_PORT if args.port is None else args.port
    if not 0 <= port <= 65535:
        raise CliError(f'--port {port}: must be 0 .. 65535')
    from kroco_ros.nodes.console_web import WebError, serve

    argv = ['--namespace', args.namespace] + ([] if args.low is None else ['--low', str(args.low)])
    try:
        serve(argv, args.host or WEB_HOST, port, args.token)
    except WebError as e:
        raise CliError(str(e)) from e
    return 0


def _run_terminal(args) -> int:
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
