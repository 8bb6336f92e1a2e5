"""`kroco correct WINDOW_ID SKILL`: the teacher's verdict on a window's label, and its receipt.

Publishes one SkillCorrection (`--withdraw`: the withdrawal of the window's latest verdict;
`--teacher NAME`: who judged) and waits for the classifier's SkillCorrectionReceipt that
answers it (same window id and stamp); with `--until-in-model` also for the second one,
which says the model version that contains it or that its retraining failed. Exit 0 when
it was stored (and, asked to wait, is in a model), 1 when it was refused or its retraining
failed (the reason is printed), 2 when no classifier answered in time.
"""

from __future__ import annotations

import argparse

from kroco_ros.cli import CliError
from kroco_ros.cli.options import one_shot_node


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('window_id', type=int, help='the window, as in its skill label')
    p.add_argument(
        'skill',
        nargs='?',
        default='',
        help='the skill it really is (the same as the label accepts it); none with --withdraw',
    )
    p.add_argument('--teacher', default='', help='who judged (at most 64 characters)')
    p.add_argument('--withdraw', action='store_true', help="take back the window's latest verdict")
    p.add_argument(
        '--until-in-model',
        action='store_true',
        help='also wait for the receipt that says which model version contains it',
    )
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

    from kroco_msgs.msg import SkillCorrection, SkillCorrectionReceipt
    from kroco_ros.core.recognition.receipt import IN_MODEL, RETRAIN_FAILED
    from kroco_ros.messages.qos import ALL_KEPT
    from kroco_ros.messages.topics import SKILL_CORRECTION_RECEIPTS, SKILL_CORRECTIONS

    if not 0 <= args.window_id <= 0xFFFFFFFF:
        raise CliError(f'window id {args.window_id} is not a uint32')
    if not args.skill and not args.withdraw:
        raise CliError('name the skill the window really is, or give --withdraw')
    # The skill goes as typed: the classifier decides and says why in its receipt.
    with one_shot_node('kroco_correct') as (node, ex):
        msg = SkillCorrection(
            window_id=args.window_id,
            skill=args.skill,
            teacher=args.teacher,
            withdraw=args.withdraw,
        )
        msg.header.stamp = node.get_clock().now().to_msg()
        answered = threading.Event()
        got = []

        def on_receipt(r: SkillCorrectionReceipt) -> None:
            if r.window_id == msg.window_id and r.correction_stamp == msg.header.stamp:
                got.append(r)
                if not (args.until_in_model and r.stored and r.status < IN_MODEL):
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
        what = 'withdrawal' if args.withdraw else args.skill
        if not r.stored:
            print(f'window {args.window_id}: {what} refused: {r.reason}')
            return 1
        if args.withdraw:
            verdict = 'verdict withdrawn'
        else:
            verdict = f'{r.skill} ' + ('accepted (confirmed example)' if r.confirmed else 'stored')
        print(f'window {args.window_id}: {verdict}' + (f' ({r.reason})' if r.reason else ''))
        if args.until_in_model:
            last = got[-1]
            if last.status == RETRAIN_FAILED:
                print(f'window {args.window_id}: not in a model: {last.reason}')
                return 1
            if last.status != IN_MODEL:
                raise CliError(
                    f'window {args.window_id}: stored, but no model contains it after '
                    f'{args.wait:g} s'
                )
            print(f'window {args.window_id}: in model version {last.model_version}')
    return 0
