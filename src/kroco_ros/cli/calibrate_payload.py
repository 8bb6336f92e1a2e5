"""`kroco calibrate-payload`: identify a held tool's payload (mass, centre of mass) and the
sensor's bias from still poses (docs/conditioning.md), in a recording or live, and write
it as a payload file the segmenter's conditioning subtracts.
"""

from __future__ import annotations

import argparse
import sys

from . import CliError
from .calibration_input import add_stream_arguments, streams
from .options import profile_values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        'source',
        metavar='SOURCE',
        nargs='?',
        help='rosbag2 directory or .h5 dataset of still poses (or --live)',
    )
    parser.add_argument('-o', '--output', default='payload.yaml', metavar='FILE')
    add_stream_arguments(parser)
    parser.add_argument(
        '--live', action='store_true', help="read the running driver's sensor topics instead"
    )
    parser.add_argument(
        '--duration', type=float, default=30.0, metavar='S', help='with --live (default 30)'
    )
    parser.add_argument(
        '--driver-subtracts-payload',
        action=argparse.BooleanOptionalAction,
        help='the driver subtracts its configured payload (default: as the profile says)',
    )
    parser.add_argument(
        '--gravity',
        type=float,
        nargs=3,
        default=(0.0, 0.0, -9.80665),
        metavar=('GX', 'GY', 'GZ'),
        help='gravity in the base frame [m/s^2] (default: base z up)',
    )


def run(args) -> int:
    from kroco_ros.core.conditioning import (
        PayloadError,
        identify_payload,
        merge_still_blocks,
        still_blocks,
    )

    if not args.live and not args.source:
        raise CliError('give a recording (bag or .h5 dataset) or --live')
    driver = args.driver_subtracts_payload
    if driver is None:  # as the profile says
        driver = bool(profile_values(args).get('driver_subtracts_payload', False))
    blocks = []
    for t, f, m, q, spans in streams(args):
        found = still_blocks(t, f, m, q)
        # Annotated demonstrations are contact: a press held still is no free pose.
        found = [
            b for b in found if not any(b.end > a - 1 and b.start < e + 1 for a, e in spans or ())
        ]
        blocks += merge_still_blocks(found)
    try:
        p = identify_payload(
            [b.orientation for b in blocks],
            [b.force for b in blocks],
            [b.torque for b in blocks],
            gravity=args.gravity,
            driver_subtracts_payload=driver,
        )
    except PayloadError as e:
        raise CliError(str(e)) from None
    from dataclasses import replace

    p = replace(
        p,
        note=f'identified by kroco calibrate-payload from {args.source or "the live topics"}',
    )
    if p.residual_force > 0.5 or p.residual_torque > 0.05:
        print(
            f'warning: the still poses fit one payload badly (residual {p.residual_force:.2f} N '
            f'/ {p.residual_torque:.3f} Nm): was the tool touching something or held by hand?',
            file=sys.stderr,
        )
    p.save(args.output)
    print(
        f'{p.poses} still poses: mass {p.mass:.3f} kg, centre of mass '
        f'({p.com[0]:.4f}, {p.com[1]:.4f}, {p.com[2]:.4f}) m, force bias '
        f'({p.force_bias[0]:.3f}, {p.force_bias[1]:.3f}, {p.force_bias[2]:.3f}) N, torque '
        f'bias ({p.torque_bias[0]:.4f}, {p.torque_bias[1]:.4f}, {p.torque_bias[2]:.4f}) Nm; '
        f'residual {p.residual_force:.3f} N / {p.residual_torque:.4f} Nm; written to {args.output}'
    )
    return 0
