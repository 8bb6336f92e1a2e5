"""`kroco correct WINDOW_ID SKILL`: the teacher's verdict on a window's label, and its receipt.

Publishes one SkillCorrection and waits for the classifier's SkillCorrectionReceipt that
answers it (same window id and stamp). Exit 0 when it was stored, 1 when it was refused
(the reason is printed), 2 when no classifier answered in time.
"""

from __future__ import annotations

import argparse

from kroco_ros.cli import CliError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('window_id', type=int, help='the window, as in its skill label')
    p.add_argument('skill', help='the skill it really is (the same as the label accepts it)')
    p.add_argument(
        '--wait',
        type=float,
        default=5.0,
        metavar='S',
        help='how long to wait for a classifier and for its receipt (default 5 s)',
    )


def run(args) -> int:
    import threading
    import time

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from kroco_msgs.msg import SkillCorrection, SkillCorrectionReceipt
    from kroco_ros.messages.qos import ALL_KEPT
    from kroco_ros.messages.topics import SKILL_CORRECTION_RECEIPTS, SKILL_CORRECTIONS

    if not 0 <= args.window_id <= 0xFFFFFFFF:
        raise CliError(f'window id {args.window_id} is not a uint32')
    # The skill goes as typed: the classifier decides and says why in its receipt.
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node('kroco_correct', context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        msg = SkillCorrection(window_id=args.window_id, skill=args.skill)
        msg.header.stamp = node.get_clock().now().to_msg()
        answered = threading.Event()
        got = []

        def on_receipt(r: SkillCorrectionReceipt) -> None:
            if r.window_id == msg.window_id and r.correction_stamp == msg.header.stamp:
                got.append(r)
                answered.set()

        node.create_subscription(
            SkillCorrectionReceipt, SKILL_CORRECTION_RECEIPTS, on_receipt, ALL_KEPT
        )
        pub = node.create_publisher(SkillCorrection, SKILL_CORRECTIONS, ALL_KEPT)
        deadline = time.monotonic() + args.wait
        # Spinning waits on the graph and the receipt (no sleeps): until a classifier
        # subscribes and publishes receipts, then until its answer arrives.
        while time.monotonic() < deadline and not (
            pub.get_subscription_count() and node.count_publishers(SKILL_CORRECTION_RECEIPTS)
        ):
            ex.spin_once(timeout_sec=0.05)
        if not pub.get_subscription_count():
            raise CliError(
                f'nobody subscribes to {SKILL_CORRECTIONS} after {args.wait:g} s; '
                'is the classifier running (on this ROS_DOMAIN_ID)?'
            )
        pub.publish(msg)
        while not answered.is_set() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=max(0.0, min(0.1, deadline - time.monotonic())))
        if not got:
            raise CliError(
                f'window {args.window_id}: sent, but no receipt within {args.wait:g} s; '
                'it may not have been stored'
            )
        r = got[0]
        if not r.stored:
            print(f'window {args.window_id}: {args.skill} refused: {r.reason}')
            return 1
        verdict = 'accepted (confirmed example)' if r.confirmed else 'stored'
        first = f', in model version {r.model_version}' if r.model_version else ''
        print(f'window {args.window_id}: {r.skill} {verdict}{first}')
        ex.shutdown()
        node.destroy_node()
    finally:
        ctx.try_shutdown()
    return 0
