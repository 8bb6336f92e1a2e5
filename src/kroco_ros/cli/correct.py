"""`kroco correct WINDOW_ID SKILL`: the teacher's verdict on a window's label."""

from __future__ import annotations

import argparse

from kroco_ros.cli import CliError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('window_id', type=int, help='the window, as in its skill label')
    p.add_argument('skill', help='the skill it really is (the same as the label accepts it)')
    p.add_argument(
        '--wait',
        type=float,
        default=3.0,
        metavar='S',
        help='how long to wait for the classifier to subscribe (default 3 s)',
    )


def run(args) -> int:
    import time

    import rclpy
    from rclpy.context import Context

    from kroco_msgs.msg import SkillCorrection
    from kroco_ros.core.skills import UnknownSkillError, skill_id

    try:
        skill = skill_id(args.skill)
    except UnknownSkillError as e:
        raise CliError(str(e)) from None
    if not 0 <= args.window_id <= 0xFFFFFFFF:
        raise CliError(f'window id {args.window_id} is not a uint32')
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node('kroco_correct', context=ctx)
        pub = node.create_publisher(SkillCorrection, 'skill_corrections', 10)
        deadline = time.monotonic() + args.wait
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        if pub.get_subscription_count() == 0:
            raise CliError(
                f'nobody subscribes to skill_corrections after {args.wait:g} s; '
                'is the classifier running (on this ROS_DOMAIN_ID)?'
            )
        msg = SkillCorrection(window_id=args.window_id, skill=skill)
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
        time.sleep(0.3)  # reliable delivery needs the writer alive a moment
        print(f'window {args.window_id}: {skill} sent')
        node.destroy_node()
    finally:
        ctx.try_shutdown()
    return 0
