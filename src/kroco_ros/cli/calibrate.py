"""`kroco calibrate`: measure the noise floor of free motion and propose contact
thresholds (docs/conditioning.md), from a rosbag2 recording (joined exactly as the
segmenter joins it) or a KROCO-layout dataset.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from . import CliError
from .calibration_input import add_stream_arguments, streams
from .options import add_conditioning_arguments, conditioning_from_args, sensor_config

#: Proposed thresholds are this factor above the noise floor (the 99.9th percentile of the
#: wrench norms in free motion) by default.
DEFAULT_MARGIN = 1.5
FLOOR_PERCENTILE = 99.9


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('source', metavar='SOURCE', help='rosbag2 directory or .h5 dataset')
    add_stream_arguments(parser)
    parser.add_argument(
        '--margin',
        type=float,
        default=DEFAULT_MARGIN,
        help=f'thresholds this factor above the noise floor (default {DEFAULT_MARGIN})',
    )
    parser.add_argument(
        '--all-free',
        action='store_true',
        help='the whole recording is free motion (else: outside annotations, or outside '
        "the windows today's thresholds cut)",
    )
    parser.add_argument(
        '--force-threshold',
        type=float,
        metavar='N',
        help="today's threshold, to tell contacts from free motion (default: the profile's)",
    )
    parser.add_argument('--torque-threshold', type=float, metavar='NM')
    parser.add_argument('-o', '--output', default='', metavar='FILE', help='write a params file')
    add_conditioning_arguments(parser)


def _free_mask(t, f, m, spans, params, all_free: bool) -> np.ndarray:
    from kroco_ros.core.recognition.segmentation import segment_indices

    free = np.ones(len(t), bool)
    if all_free:
        return free
    guard = max(params.gap_s, 0.5)
    if spans is None:
        spans = [(t[a], t[b - 1]) for a, b in segment_indices(t, f, m, params)]
    for a, b in spans:
        free &= ~((t >= a - guard) & (t <= b + guard))
    return free


def run(args) -> int:
    from kroco_ros.core.recognition.segmentation import SegmentationParams

    if not args.margin >= 1.0:
        raise CliError('--margin must be at least 1')
    from dataclasses import replace

    params = sensor_config(args.profile).segmentation
    given = {'force_threshold': args.force_threshold, 'torque_threshold': args.torque_threshold}
    try:
        params = replace(params, **{k: v for k, v in given.items() if v is not None})
    except ValueError as e:
        raise CliError(str(e)) from None
    paper = SegmentationParams()  # what the shipped model was trained with
    conditioning = conditioning_from_args(args)
    fn_parts, mn_parts, total, dts = [], [], 0, []
    for t, f, m, _q, spans in streams(args, conditioning, params):
        free = _free_mask(t, f, m, spans, params, args.all_free)
        total += len(t)
        dts.append(np.diff(t))
        fn_parts.append(np.linalg.norm(f[free], axis=1))
        mn_parts.append(np.linalg.norm(m[free], axis=1))
    fn, mn = np.concatenate(fn_parts), np.concatenate(mn_parts)
    if len(fn) < 50:
        raise CliError(
            f'only {len(fn)} free-motion samples of {total}: record free motion '
            '(move the arm without touching anything) and pass --all-free'
        )
    floor_f = float(np.percentile(fn, FLOOR_PERCENTILE))
    floor_m = float(np.percentile(mn, FLOOR_PERCENTILE))
    prop_f = max(args.margin * floor_f, paper.force_threshold)
    prop_m = max(args.margin * floor_m, paper.torque_threshold)
    print(
        f'free motion: {len(fn)} of {total} samples; noise floor (p{FLOOR_PERCENTILE:g}) '
        f'|f| {floor_f:.3f} N, |m| {floor_m:.4f} Nm (median {np.median(fn):.3f} N, '
        f'{np.median(mn):.4f} Nm)'
    )
    dt = np.concatenate(dts)
    if len(dt) and np.median(dt) > 0:
        print(f'wrench sample rate: {1.0 / np.median(dt):.4g} Hz (median; filter_rate_hz)')
    print(
        f'proposed: force_threshold {prop_f:.3g} N, torque_threshold {prop_m:.3g} Nm '
        f'({args.margin:g} x the floor, never below {paper.force_threshold:g} N / '
        f'{paper.torque_threshold:g} Nm, the thresholds the shipped model was trained with)'
    )
    if args.output:
        from kroco_ros.core.atomic import atomic_path

        text = (
            f'# kroco calibrate {args.source}: noise floor {floor_f:.3f} N / {floor_m:.4f} Nm '
            f'(p{FLOOR_PERCENTILE:g} of free motion), margin {args.margin:g}\n'
            'kroco_segmenter:\n  ros__parameters:\n'
            f'    force_threshold: {prop_f:.3g}\n    torque_threshold: {prop_m:.3g}\n'
        )
        with atomic_path(args.output) as tmp:
            Path(tmp).write_text(text)
        print(f'written to {args.output}', file=sys.stderr)
    return 0
