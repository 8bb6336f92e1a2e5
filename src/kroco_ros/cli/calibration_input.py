"""What `kroco calibrate` and `kroco calibrate-payload` read: the joined sensor samples of
a rosbag2 recording, of a KROCO-layout dataset, or of the live topics, exactly as the
segmenter joins them (the profile's topics, frames and sign; docs/conditioning.md).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

import numpy as np

from . import CliError
from .options import add_profile_argument, sensor_config


def add_stream_arguments(parser: argparse.ArgumentParser) -> None:
    """Where the sensor topics are: their namespace and the profile that names them."""
    parser.add_argument('--namespace', default='', metavar='NS', help='topic namespace')
    add_profile_argument(
        parser, help="the segmenter's sensor profile (config/profiles/NAME.yaml or a path)"
    )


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


def streams(args, conditioning=None, params=None):
    """[(t [s], force, torque, orientation, contact spans [(a, b)] or None)] per stream:
    the joined samples exactly as the segmenter sees them (the profile's topics, frames
    and sign), after `conditioning` if given; `params` replaces the profile's
    segmentation parameters."""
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
