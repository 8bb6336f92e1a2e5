"""`kroco bag record|play|info`: rosbag2 recordings of the graph, without the ros2 CLI."""

from __future__ import annotations

import argparse
import signal
import sys
import time

from kroco_ros.cli import CliError
from kroco_ros.cli.options import add_profile_argument, sensor_config
from kroco_ros.messages.topics import CONTRACT_TOPICS, GRAPH_OUTPUTS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest='bag_command', metavar='ACTION')
    rec = sub.add_parser(
        'record',
        help='record the contract topics of a running graph',
        description='Record topics of a running graph into a new rosbag2 '
        'directory (raw CDR, message definitions stored). Stop '
        'with Ctrl-C (SIGINT) or SIGTERM.',
    )
    rec.add_argument('out', metavar='OUT', help='new bag directory (must not exist)')
    rec.add_argument(
        '--topics',
        nargs='+',
        metavar='TOPIC',
        default=list(CONTRACT_TOPICS),
        help='contract topics to record (default: all of them)',
    )
    add_profile_argument(
        rec,
        help="also record the sensor topics of a profile (a real arm's wrench, pose and "
        'gripper: config/profiles/NAME.yaml or a path), with its QoS',
    )
    rec.add_argument(
        '--namespace',
        default='',
        metavar='NS',
        help='record the topics in namespace NS (as `kroco launch --namespace`)',
    )
    rec.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    rec.add_argument(
        '--no-compression',
        action='store_true',
        help='do not zstd-compress (MCAP chunks / sqlite3 messages)',
    )
    rec.add_argument(
        '--duration',
        type=float,
        metavar='S',
        help='stop after S seconds (default: until interrupted)',
    )
    rec.add_argument(
        '--flush-interval',
        type=float,
        default=1.0,
        metavar='S',
        help='close and flush an MCAP chunk at least every S seconds; a killed '
        'recorder loses at most that much (default 1)',
    )
    rec.add_argument(
        '--stop-after',
        nargs=2,
        metavar=('TOPIC', 'N'),
        help='stop once N messages arrived on TOPIC (plus --linger), e.g. '
        '`--stop-after annotations 8` for a scripted session',
    )
    rec.add_argument(
        '--linger',
        type=float,
        default=3.0,
        metavar='S',
        help='with --stop-after: keep recording S more seconds (default 3), '
        'for the windows and labels that follow',
    )
    rec.add_argument(
        '-v', '--verbose', action='store_true', help='print a line whenever a chunk is flushed'
    )

    play = sub.add_parser(
        'play',
        help='publish a recording with its original timing',
        description='Publish a recording: stored CDR bytes, header stamps '
        'kept, original timing scaled by --rate.',
    )
    play.add_argument('bag', metavar='BAG')
    play.add_argument(
        '--rate', type=float, default=1.0, help='speed factor (2 = twice as fast; default 1)'
    )
    play.add_argument(
        '--topics',
        nargs='+',
        metavar='TOPIC',
        help="only these topics (default: all in the bag but the graph's own outputs and "
        'corrections: ' + ', '.join(GRAPH_OUTPUTS) + ')',
    )
    play.add_argument(
        '--all', action='store_true', help="every topic in the bag, the graph's outputs too"
    )
    play.add_argument('--loop', action='store_true', help='start again at the end')
    play.add_argument(
        '--clock',
        nargs='?',
        type=float,
        const=100.0,
        default=0.0,
        metavar='HZ',
        help='publish /clock with the recording time (default 100 Hz)',
    )
    play.add_argument(
        '--wait',
        type=float,
        default=5.0,
        metavar='S',
        help='wait up to S s for every topic to have a subscriber (default 5; '
        'discovery of a new process can take a few seconds)',
    )
    play.add_argument('-q', '--quiet', action='store_true')

    info = sub.add_parser('info', help='topics, types, counts, duration and storage of a bag')
    info.add_argument('bag', metavar='BAG')

    rep = sub.add_parser(
        'repair',
        help='copy a bag into a new, complete one (an unfinished '
        'recording: up to its last complete chunk)',
    )
    rep.add_argument('bag', metavar='BAG')
    rep.add_argument('out', metavar='OUT', help='new bag directory (must not exist)')
    rep.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    parser.set_defaults(_bag_parser=parser)


def run(args: argparse.Namespace) -> int:
    from kroco_ros.bags.errors import BagError

    action = getattr(args, 'bag_command', None)
    if action is None:
        args._bag_parser.print_help()
        return 2
    try:
        return {'record': _record, 'play': _play, 'info': _info, 'repair': _repair}[action](args)
    except BagError as e:
        raise CliError(str(e)) from None


def _info(args) -> int:
    from kroco_ros.bags.info import format_info
    from kroco_ros.bags.reader import BagReader

    reader = BagReader(args.bag)
    print(format_info(reader.info))
    for w in reader.info.warnings:
        print(f'warning: {w}', file=sys.stderr)
    return 0


def _repair(args) -> int:
    from kroco_ros.bags.repair import repair_bag

    reader = repair_bag(args.bag, args.out, args.storage)
    for w in reader.info.warnings:
        print(f'warning: {w}', file=sys.stderr)
    print(
        f'wrote {reader.info.message_count} messages of {len(reader.info.topics)} topics '
        f'to {args.out}'
    )
    return 0


class _StopFlag:
    """SIGINT and SIGTERM end a recording or a replay cleanly (bag closed)."""

    def __init__(self) -> None:
        self.stop = False
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._set)

    def _set(self, *_):
        self.stop = True


def _ros_init():
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    # Our own handlers, so a signal closes the bag instead of raising somewhere inside rclpy.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    return rclpy


def _record(args) -> int:
    from kroco_ros.bags.typestore import normalise_topic
    from kroco_ros.bags.writer import BagWriter

    topics = [normalise_topic(t) for t in args.topics]
    unknown = [t for t in topics if t not in CONTRACT_TOPICS]
    if unknown:
        raise CliError(
            f'not a contract topic: {", ".join(unknown)} (choose from {", ".join(CONTRACT_TOPICS)})'
        )
    if args.flush_interval <= 0:
        raise CliError('--flush-interval must be positive')
    stop_n = 0
    if args.stop_after:
        if normalise_topic(args.stop_after[0]) not in topics:
            raise CliError(f'--stop-after: {args.stop_after[0]} is not recorded')
        try:
            stop_n = int(args.stop_after[1])
        except ValueError:
            raise CliError(f'--stop-after: {args.stop_after[1]!r} is not a count') from None
    extra = {}
    if args.profile:
        from kroco_ros.messages.qos import sensor_qos

        config = sensor_config(args.profile)
        qos = sensor_qos(config.qos)
        for part, name in config.topics.items():
            if normalise_topic(name) not in topics:
                extra[name] = (config.msgtype(part), qos)
    writer = BagWriter(
        args.out,
        args.storage,
        compress=not args.no_compression,
        flush_interval_s=args.flush_interval,
    )
    flag = _StopFlag()
    rclpy = _ros_init()
    from rclpy.executors import SingleThreadedExecutor

    from kroco_ros.bags.recorder import Recorder

    ns = '/' + args.namespace.strip('/')
    node = rclpy.create_node('kroco_bag_recorder', namespace=ns)
    on_flush = (lambda n: print(f'flushed {n} messages', flush=True)) if args.verbose else None
    recorder = Recorder(node, writer, topics, on_flush=on_flush, extra=extra)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print(
        f'recording {len(topics) + len(extra)} topics to {args.out} ({args.storage}); Ctrl-C stops',
        flush=True,
    )
    t_end = time.monotonic() + args.duration if args.duration else None
    stop_topic = (
        node.resolve_topic_name(normalise_topic(args.stop_after[0])) if args.stop_after else None
    )
    try:
        while not flag.stop and (t_end is None or time.monotonic() < t_end):
            executor.spin_once(timeout_sec=0.1)
            if writer.write_error is not None:
                break  # nothing more can be written: keep what is there and say so
            if stop_topic and recorder.counts.get(stop_topic, 0) >= stop_n:
                stop_topic = None
                t_end = min(t_end or float('inf'), time.monotonic() + args.linger)
    finally:
        recorder.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()
    if writer.write_error is not None:
        print(f'warning: {writer.write_error}', file=sys.stderr, flush=True)
        print(
            f'recorded {writer.flushed_messages} readable messages to {args.out} before '
            f'its storage filled up ({writer.lost_messages} later ones not recorded)',
            flush=True,
        )
        return 1
    counts = ', '.join(f'{k} {v}' for k, v in sorted(recorder.counts.items())) or 'nothing'
    print(f'recorded {writer.message_count} messages to {args.out}: {counts}', flush=True)
    return 0


def _play(args) -> int:
    from kroco_ros.bags.reader import BagReader
    from kroco_ros.bags.typestore import normalise_topic

    if not args.rate > 0:
        raise CliError('--rate must be positive')
    # Read and check everything before the first publish: a bad bag publishes nothing.
    reader = BagReader(args.bag)
    info = reader.info
    left_out: list[str] = []
    if args.topics:
        wanted = [normalise_topic(t) for t in args.topics]
    else:
        wanted = [normalise_topic(t.name) for t in info.topics]
        if not args.all:
            left_out = [t for t in wanted if t in GRAPH_OUTPUTS]
            wanted = [t for t in wanted if t not in GRAPH_OUTPUTS]
        if not wanted:
            raise CliError(
                f"{args.bag}: only the graph's own outputs ({', '.join(left_out)}); "
                'play them with --all or --topics'
            )
    reader.check_contract(required=wanted, wanted=wanted)
    messages = reader.messages(wanted)
    if not messages:
        raise CliError(f'{args.bag}: no messages on {", ".join(wanted)}')
    for w in info.warnings:
        print(f'warning: {w}', file=sys.stderr)
    types = {t.name: t.msgtype for t in info.topics if normalise_topic(t.name) in wanted}
    from kroco_ros.bags.ros import msg_class

    for t in types.values():
        msg_class(t)  # every type importable, before rclpy starts
    flag = _StopFlag()
    rclpy = _ros_init()
    from kroco_ros.bags.player import Player

    node = rclpy.create_node('kroco_bag_player')
    try:
        player = Player(node, types, clock_hz=args.clock)
        missing = player.wait_for_subscribers(args.wait)
        if left_out and not args.quiet:
            print(
                f"left out {', '.join(left_out)} (the graph's own outputs and corrections; "
                '--all or --topics plays them)',
                file=sys.stderr,
            )
        if missing and not args.quiet:
            print(f'no subscriber yet on {", ".join(missing)}; playing anyway', file=sys.stderr)
        if not args.quiet:
            print(
                f'playing {len(messages)} messages ({info.duration_s:.1f} s) from {args.bag} '
                f'at {args.rate:g}x',
                flush=True,
            )
        stats = player.play(messages, rate=args.rate, loop=args.loop, should_stop=lambda: flag.stop)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    if not args.quiet:
        print(
            f'published {stats.published} messages in {stats.wall_s:.2f} s '
            f'(worst lag {stats.late_max_s * 1e3:.1f} ms; all acknowledged '
            f'{stats.drain_s:.2f} s later)',
            flush=True,
        )
    return 0
