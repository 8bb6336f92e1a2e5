"""`kroco calibrate-payload` and `kroco calibrate`: identify a payload from still poses,
and measure the noise floor of free motion to propose contact thresholds
(docs/conditioning.md). Both read a rosbag2 recording (joined exactly as the segmenter
joins it) or a KROCO-layout dataset.
"""

from __future__ import annotations

import argparse
import contextlib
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
    """The conditioning flags; each one given overrides the profile's parameter."""
    g = parser.add_argument_group(
        'signal conditioning (docs/conditioning.md; off by default, or as the profile says)'
    )
    g.add_argument('--filter-cutoff', type=float, metavar='HZ', help='low-pass cutoff; 0 = off')
    g.add_argument('--filter-rate', type=float, metavar='HZ', help="the wrench's sample rate")
    g.add_argument('--payload', metavar='FILE', help="subtract this payload ('' = none)")
    g.add_argument(
        '--driver-subtracts-payload',
        action=argparse.BooleanOptionalAction,
        help='the driver already subtracts the payload configured on the robot',
    )
    g.add_argument(
        '--rezero',
        action=argparse.BooleanOptionalAction,
        help='re-zero the bias whenever the tool is still and free',
    )


def conditioning_from_args(args):
    """ConditioningParams of the profile (`args.profile`, if any) and the flags."""
    from kroco_ros.core.conditioning import PARAMETERS, PayloadError, conditioning_params

    values = {k: v for k, v in _profile_values(args).items() if k in PARAMETERS}
    flags = {
        'filter_cutoff_hz': args.filter_cutoff,
        'filter_rate_hz': args.filter_rate,
        'driver_subtracts_payload': args.driver_subtracts_payload,
        'rezero_when_still': args.rezero,
    }
    values.update({k: v for k, v in flags.items() if v is not None})
    if args.payload is not None:
        values['payload_file'] = args.payload
        values['compensate_payload'] = bool(args.payload)
    try:
        return conditioning_params(**values)
    except (ValueError, PayloadError) as e:
        raise CliError(str(e)) from None


def _profile_values(args) -> dict:
    """The segmenter parameters of `args.profile` ({} without one)."""
    if not getattr(args, 'profile', None):
        return {}
    from kroco_ros.messages.sensors import ProfileError, load_profile, profile_path

    try:
        return load_profile(profile_path(args.profile))
    except ProfileError as e:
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


def _streams(args, conditioning=None, params=None):
    """[(t [s], force, torque, orientation, contact spans [(a, b)] or None)] per stream:
    the joined samples exactly as the segmenter sees them (the profile's topics, frames
    and sign), after `conditioning` if given."""
    from kroco_ros.cli.label import sensor_config
    from kroco_ros.core.conditioning import Conditioner

    inner = Conditioner(conditioning) if conditioning is not None and conditioning.active else None
    config = sensor_config(getattr(args, 'profile', None))
    if params is not None:
        from dataclasses import replace

        config = replace(config, segmentation=params)
    if getattr(args, 'live', False):
        return [_live_stream(config, args.namespace, args.duration, inner)]
    path = Path(args.source or '')
    if path.is_dir():
        return [_bag_stream(path, args.namespace, config, inner)]
    if path.suffix in ('.h5', '.hdf5') and path.is_file():
        return _dataset_streams(path, inner)
    raise CliError(f'{args.source}: neither a rosbag2 directory nor a .h5 dataset')


def _arrays(cap: _Capture, spans, where: str):
    if not cap.rows:
        raise CliError(f'{where}: no complete sensor samples')
    t = np.array([r[0] for r in cap.rows]) * 1e-9
    arrays = [np.array([r[k] for r in cap.rows]) for k in (1, 2, 3)]
    return (t, *arrays, spans or None)


def _bag_stream(path, namespace, config, inner):
    from kroco_ros.bags.errors import BagError
    from kroco_ros.bags.offline import read_annotations, sensor_topics
    from kroco_ros.bags.reader import BagReader
    from kroco_ros.messages.sensors import SensorInput

    cap = _Capture(inner)
    try:
        reader = BagReader(path)
        names = sensor_topics(config, namespace)
        reader.check_contract(required=list(names))
        sensors = SensorInput(config, epoch_ns=0, conditioner=cap)
        for topic, _t, data in reader.messages(names):
            try:
                sensors.handle(names[topic], data)
            except Exception:
                continue  # an undecodable message: the segmenter drops it too
        sensors.stream.flush()
        spans = [(a.start, a.end) for a in read_annotations(reader, namespace)]
    except BagError as e:
        raise CliError(str(e)) from None
    return _arrays(cap, spans, str(path))


def _live_stream(config, namespace, duration, inner):
    """The sensor topics of a running driver for `duration` seconds (or until Ctrl-C)."""
    import threading

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from kroco_ros.bags.ros import msg_class
    from kroco_ros.launch import StopOnSignal
    from kroco_ros.messages.qos import sensor_qos
    from kroco_ros.messages.sensors import SensorInput

    cap = _Capture(inner)
    sensors = SensorInput(config, epoch_ns=0, conditioner=cap)
    lock = threading.Lock()
    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = Node('kroco_calibrate', namespace=namespace or None, context=ctx)

    def callback(part):
        def on_message(buf: bytes) -> None:
            # An undecodable message: the segmenter drops it too.
            with lock, contextlib.suppress(Exception):
                sensors.handle(part, buf)

        return on_message

    for part, topic in config.topics.items():
        node.create_subscription(
            msg_class(config.msgtype(part)),
            topic,
            callback(part),
            sensor_qos(config.qos),
            raw=True,
        )
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    print(
        f'listening to {", ".join(config.topics.values())} for {duration:g} s: hold the tool '
        'still in several orientations, a few seconds each',
        file=sys.stderr,
    )
    with StopOnSignal() as stop:
        stop.event.wait(duration)
    executor.shutdown(timeout_sec=2.0)
    thread.join(timeout=2.0)
    node.destroy_node()
    ctx.try_shutdown()
    with lock:
        sensors.stream.flush()
    return _arrays(cap, None, 'the live topics')


def _dataset_streams(path, inner):
    from kroco_ros.core.conditioning import Conditioner
    from kroco_ros.core.recognition.dataset import DatasetError, read_dataset

    try:
        ds = read_dataset(path)
    except (DatasetError, OSError) as e:
        raise CliError(f'{path}: {e}') from None
    out = []
    for it in ds.interactions:
        s = it.samples
        t_ns = np.round(s.t * 1e9).astype(np.int64)
        f, m = s.force, s.torque
        if inner is not None:  # each entry is a stream of its own: a fresh state
            f, m = Conditioner(inner.params).condition(t_ns, f, m, s.orientation)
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
        'source',
        metavar='SOURCE',
        nargs='?',
        help='rosbag2 directory or .h5 dataset of still poses (or --live)',
    )
    parser.add_argument('-o', '--output', default='payload.yaml', metavar='FILE')
    _add_stream_arguments(parser)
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


def _add_stream_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--namespace', default='', metavar='NS', help='topic namespace')
    parser.add_argument(
        '--profile',
        metavar='NAME',
        help="the segmenter's sensor profile (config/profiles/NAME.yaml or a path)",
    )


def run_payload(args) -> int:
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
        driver = bool(_profile_values(args).get('driver_subtracts_payload', False))
    blocks = []
    for t, f, m, q, spans in _streams(args):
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


# ------------------------------------------------------------------------ calibrate
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('source', metavar='SOURCE', help='rosbag2 directory or .h5 dataset')
    _add_stream_arguments(parser)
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

    from kroco_ros.cli.label import sensor_config

    params = sensor_config(args.profile).segmentation
    given = {'force_threshold': args.force_threshold, 'torque_threshold': args.torque_threshold}
    try:
        params = replace(params, **{k: v for k, v in given.items() if v is not None})
    except ValueError as e:
        raise CliError(str(e)) from None
    paper = SegmentationParams()  # what the shipped model was trained with
    conditioning = conditioning_from_args(args)
    fn_parts, mn_parts, total, dts = [], [], 0, []
    for t, f, m, _q, spans in _streams(args, conditioning, params):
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
