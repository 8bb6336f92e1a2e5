"""`kroco teleop`: tilt the ball-in-box by hand, from a joystick's `joy` topic or the keys
of this terminal, through kroco-teleop (nodes/teleop.py) in this process.

    kroco teleop                      # a gamepad: `joy_node` (package joy) beside it
    kroco teleop --keys               # arrows or WASD; space lets go; q quits
    kroco teleop --deadman 4 --scale 0.4 -0.4

Beside `kroco launch --policy MODEL`'s graph without its policy, or any ball-in-box
driver (`kroco-driver --ros-args -p scene:=ballbox`) with `kroco-conditioner` for the
haptic channel; `kroco bag record` beside them keeps what `kroco policy from-bag` learns
from (docs/policy.md "Teleoperation").
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('--keys', action='store_true', help="this terminal's keys instead of `joy`")
    p.add_argument(
        '--axes', type=int, nargs='+', metavar='N', help='Joy axes, one per joint (default 1 0)'
    )
    p.add_argument(
        '--joints', type=int, nargs='+', metavar='J', help='arm joints they drive (default 5 6)'
    )
    p.add_argument(
        '--scale', type=float, nargs='+', metavar='RAD_S', help='rad/s at full deflection'
    )
    p.add_argument('--deadman', type=int, metavar='BUTTON', help='a Joy button to hold')
    p.add_argument('--timeout', type=float, metavar='S', help='zero after S s without input')
    p.add_argument('--namespace', default='', help='the graph namespace')


def ros_arguments(args) -> list[str]:
    """The node's `--ros-args` for what was asked (unset: the node's defaults)."""
    rules = []
    for name, value in (('axes', args.axes), ('joints', args.joints)):
        if value is not None:
            rules.append(f'{name}:=[{", ".join(str(int(v)) for v in value)}]')
    if args.scale is not None:
        rules.append(f'scale:=[{", ".join(str(float(v)) for v in args.scale)}]')
    if args.deadman is not None:
        rules.append(f'deadman_button:={int(args.deadman)}')
    if args.timeout is not None:
        rules.append(f'input_timeout_s:={float(args.timeout)}')
    out = ['--ros-args']
    for r in rules:
        out += ['-p', r]
    if args.namespace.strip('/'):
        out += ['-r', f'__ns:=/{args.namespace.strip("/")}']
    return out


def run(args) -> int:
    import os

    from kroco_ros.nodes.runner import run_node
    from kroco_ros.nodes.teleop import TeleopNode

    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

    def make(**kwargs):
        node = TeleopNode(**kwargs)
        if args.keys:
            _keys(node)
        return node

    try:
        run_node('kroco teleop', make, args=['kroco-teleop', *ros_arguments(args)])
    except SystemExit as e:
        return int(e.code or 0)
    return 0


def _keys(node) -> None:
    """Read this terminal's keys in a thread; a node timer feeds the latest key's axes to
    the node while its hold lasts (core/teleop.py KEY_HOLD_S), on the executor's thread."""
    import sys
    import threading
    import time

    from kroco_ros.core.teleop import KEY_HOLD_S, key_axes

    if not sys.stdin.isatty():
        raise ValueError('--keys needs a terminal on standard input')
    held: list = [None, 0.0]  # axes, until (monotonic)
    mapping = node.teleop.mapping

    def read() -> None:
        import termios
        import tty

        fd = sys.stdin.fileno()
        saved = termios.tcgetattr(fd)
        try:
            tty.setcbreak(fd)
            while True:
                key = sys.stdin.read(1)
                if key == '\x1b':
                    key += sys.stdin.read(2)
                if key in ('q', '\x03', ''):
                    break
                axes = key_axes(key, mapping)
                held[:] = [axes, time.monotonic() + KEY_HOLD_S] if axes else [None, 0.0]
        finally:
            termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        import signal

        os_kill(signal.SIGINT)  # q: stop as Ctrl-C does

    def feed() -> None:
        axes, until = held
        if axes is not None and time.monotonic() < until:
            node.feed(axes, [1] * 64)  # a key held counts as the deadman held
        elif axes is not None:
            held[:] = [None, 0.0]

    node.create_timer(0.03, feed)
    threading.Thread(target=read, daemon=True).start()
    node.get_logger().info('keys: arrows or WASD tilt, space lets go, q quits')


def os_kill(sig: int) -> None:
    import os

    os.kill(os.getpid(), sig)
