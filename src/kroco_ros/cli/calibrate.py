"""`kroco calibrate-payload` and `kroco calibrate`: identify a payload from still poses,
and measure the noise floor of free motion to propose contact thresholds
(docs/conditioning.md). Both read a rosbag2 recording (joined exactly as the segmenter
joins it) or a KROCO-layout dataset.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from . import CliError

#: Proposed thresholds are this factor above the noise floor (the 99.9th percentile of the
#: wrench norms in free motion) by default.
DEFAULT_MARGIN = 1.5
FLOOR_PERCENTILE = 99.9


# ----------------------------------------------------------------- shared arguments
def add_conditioning_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group('signal conditioning (docs/conditioning.md; all off by default)')
    g.add_argument('--filter-cutoff', type=float, default=0.0, metavar='HZ')
    g.add_argument(
        '--filter-rate', type=float, default=0.0, metavar='HZ', help="the wrench's sample rate"
    )
    g.add_argument('--payload', default='', metavar='FILE', help='subtract this payload')
    g.add_argument(
        '--driver-subtracts-payload',
        action='store_true',
        help='the driver already subtracts the payload configured on the robot',
    )
    g.add_argument('--rezero', action='store_true', help='re-zero the bias when still and free')


def conditioning_from_args(args):
    from kroco_ros.core.conditioning import PayloadError, conditioning_params

    try:
        return conditioning_params(
            filter_cutoff_hz=args.filter_cutoff,
            filter_rate_hz=args.filter_rate,
            compensate_payload=bool(args.payload),
            payload_file=args.payload,
            driver_subtracts_payload=args.driver_subtracts_payload,
            rezero_when_still=args.rezero,
        )
    except (ValueError, PayloadError) as e:
        raise CliError(str(e)) from None


# ------------------------------------------------------------------- the stream
class _Capture:
    """A conditioner that keeps every joined sample (after `inner`, if any)."""

    def __init__(self, inner=None):
        self.inner = inner
        self.rows: list[tuple] = []

    def __call__(self, t_ns, force, torque, orientation):
        if self.inner is not None:
            force, torque = self.inner(t_ns, force, torque, orientation)
        self.rows.append((t_ns, np.array(force), np.array(torque), np.array(orientation)))
        return force, torque


def _streams(source: str, namespace: str, conditioning=None, params=None):
    """[(t [s], force, torque, orientation, free spans [(a, b)] or None)] per stream."""
    from kroco_ros.core.conditioning import Conditioner
    from kroco_ros.core.segmentation import SegmentationParams

    params = params or SegmentationParams()
    inner = Conditioner(conditioning) if conditioning is not None and conditioning.active else None
    path = Path(source)
    if path.is_dir():
        return [_bag_stream(path, namespace, inner, params)]
    if path.suffix in ('.h5', '.hdf5'):
        return _dataset_streams(path, inner)
    raise CliError(f'{source}: neither a rosbag2 directory nor a .h5 dataset')


def _bag_stream(path, namespace, inner, params):
    from kroco_ros.bags.errors import BagError
    from kroco_ros.bags.offline import _topic, read_annotations
    from kroco_ros.bags.reader import BagReader
    from kroco_ros.bags.typestore import SENSOR_TOPICS
    from kroco_ros.core.stream import StreamSegmenter
    from kroco_ros.nodes.convert import decode_gripper, decode_pose, decode_wrench

    try:
        reader = BagReader(path)
        cap = _Capture(inner)
        seg = StreamSegmenter(params, epoch_ns=0, conditioner=cap)
        add = {
            'wrench': (seg.add_wrench, decode_wrench),
            'pose': (seg.add_pose, decode_pose),
            'gripper': (seg.add_gripper, decode_gripper),
        }
        names = {_topic(namespace, t): t for t in SENSOR_TOPICS}
        for topic, _t, data in reader.messages(names):
            fn, decode = add[names[topic]]
            try:
                fn(*decode(data))
            except Exception:
                continue  # an undecodable message: the segmenter drops it too
        seg.flush()
        spans = [(a.start, a.end) for a in read_annotations(reader, namespace)]
    except BagError as e:
        raise CliError(str(e)) from None
    if not cap.rows:
        raise CliError(f'{path}: no complete wrench/pose/gripper samples')
    t = np.array([r[0] for r in cap.rows]) * 1e-9
    arrays = [np.array([r[k] for r in cap.rows]) for k in (1, 2, 3)]
    return (t, *arrays, spans or None)


def _dataset_streams(path, inner):
    from kroco_ros.core.dataset import DatasetError, read_dataset

    try:
        ds = read_dataset(path)
    except (DatasetError, OSError) as e:
        raise CliError(f'{path}: {e}') from None
    out = []
    for it in ds.interactions:
        s = it.samples
        t_ns = np.round(s.t * 1e9).astype(np.int64)
        f, m = s.force, s.torque
        if inner is not None:
            inner.__init__(inner.params)  # a fresh state per entry
            f, m = inner.condition(t_ns, f, m, s.orientation)
        spans = None
        if 'contact_start' in it.attrs and 'contact_end' in it.attrs:
            spans = [(float(it.attrs['contact_start']), float(it.attrs['contact_end']))]
        out.append((s.t, f, m, s.orientation, spans))
    if not out:
        raise CliError(f'{path}: no interactions')
    return out


# ------------------------------------------------------------------ calibrate-payload
def add_payload_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        'source', metavar='SOURCE', help='rosbag2 directory or .h5 dataset of still poses'
    )
    parser.add_argument('-o', '--output', default='payload.yaml', metavar='FILE')
    parser.add_argument('--namespace', default='', help='topic namespace in the bag')
    parser.add_argument(
        '--driver-subtracts-payload',
        action='store_true',
        help='the recording comes from a driver that subtracts its configured payload',
    )
    parser.add_argument(
        '--gravity',
        type=float,
        nargs=3,
        default=(0.0, 0.0, -9.80665),
        metavar=('GX', 'GY', 'GZ'),
        help='gravity in the base frame [m/s^2] (default: base z up)',
    )


def run_payload(args) -> int:
    from kroco_ros.core.conditioning import (
        PayloadError,
        identify_payload,
        merge_still_blocks,
        still_blocks,
    )

    blocks = []
    for t, f, m, q, _spans in _streams(args.source, args.namespace):
        blocks += merge_still_blocks(still_blocks(t, f, m, q))
    try:
        p = identify_payload(
            [b.orientation for b in blocks],
            [b.force for b in blocks],
            [b.torque for b in blocks],
            gravity=args.gravity,
            driver_subtracts_payload=args.driver_subtracts_payload,
        )
    except PayloadError as e:
        raise CliError(str(e)) from None
    from dataclasses import replace

    p = replace(p, note=f'identified by kroco calibrate-payload from {args.source}')
    p.save(args.output)
    print(
        f'{p.poses} still poses: mass {p.mass:.3f} kg, centre of mass '
        f'({p.com[0]:.4f}, {p.com[1]:.4f}, {p.com[2]:.4f}) m, force bias '
        f'({p.force_bias[0]:.3f}, {p.force_bias[1]:.3f}, {p.force_bias[2]:.3f}) N, torque '
        f'bias ({p.torque_bias[0]:.4f}, {p.torque_bias[1]:.4f}, {p.torque_bias[2]:.4f}) Nm; '
        f'residual {p.residual_force:.3f} N / {p.residual_torque:.4f} Nm; written to {args.output}'
    )
    return 0


# ------------------------------------------------------------------------ calibrate
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('source', metavar='SOURCE', help='rosbag2 directory or .h5 dataset')
    parser.add_argument('--namespace', default='', help='topic namespace in the bag')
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
    parser.add_argument('--force-threshold', type=float, default=2.0, metavar='N')
    parser.add_argument('--torque-threshold', type=float, default=0.3, metavar='NM')
    parser.add_argument('-o', '--output', default='', metavar='FILE', help='write a params file')
    add_conditioning_arguments(parser)


def _free_mask(t, f, m, spans, params, all_free: bool) -> np.ndarray:
    from kroco_ros.core.segmentation import segment_indices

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
    from kroco_ros.core.segmentation import SegmentationParams

    if not args.margin >= 1.0:
        raise CliError('--margin must be at least 1')
    params = SegmentationParams(args.force_threshold, args.torque_threshold)
    conditioning = conditioning_from_args(args)
    fn, mn, total = [], [], 0
    for t, f, m, _q, spans in _streams(args.source, args.namespace, conditioning, params):
        free = _free_mask(t, f, m, spans, params, args.all_free)
        total += len(t)
        fn.append(np.linalg.norm(f[free], axis=1))
        mn.append(np.linalg.norm(m[free], axis=1))
    fn, mn = np.concatenate(fn), np.concatenate(mn)
    if len(fn) < 50:
        raise CliError(
            f'only {len(fn)} free-motion samples of {total}: record free motion '
            '(move the arm without touching anything) and pass --all-free'
        )
    floor_f = float(np.percentile(fn, FLOOR_PERCENTILE))
    floor_m = float(np.percentile(mn, FLOOR_PERCENTILE))
    prop_f = max(args.margin * floor_f, args.force_threshold)
    prop_m = max(args.margin * floor_m, args.torque_threshold)
    print(
        f'free motion: {len(fn)} of {total} samples; noise floor (p{FLOOR_PERCENTILE:g}) '
        f'|f| {floor_f:.3f} N, |m| {floor_m:.4f} Nm (median {np.median(fn):.3f} N, '
        f'{np.median(mn):.4f} Nm)'
    )
    print(
        f'proposed: force_threshold {prop_f:.3g} N, torque_threshold {prop_m:.3g} Nm '
        f'({args.margin:g} x the floor, never below {args.force_threshold:g} N / '
        f'{args.torque_threshold:g} Nm, the thresholds the model was trained with)'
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
