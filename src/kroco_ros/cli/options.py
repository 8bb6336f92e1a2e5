"""The options several `kroco` subcommands share, and what they mean.

`--profile` (a sensor profile of config/profiles/, or a path) is declared here once and
read into the segmenter's sensor configuration here; so are the signal conditioning flags
(docs/conditioning.md), how a training dataset is read (`kroco train` and `kroco
evaluate`), and the short-lived node of a command that asks a running graph once (`kroco
correct`, `kroco model`). The subcommands import this module; it imports none of them.
"""

from __future__ import annotations

import argparse
import contextlib

from . import CliError


def add_profile_argument(parser: argparse.ArgumentParser, help: str) -> None:
    """`--profile NAME`: what the profile is for is the subcommand's `help`."""
    parser.add_argument('--profile', metavar='NAME', help=help)


def sensor_config(profile: str | None):
    """The segmenter's sensor configuration of a profile (None: the defaults)."""
    from kroco_ros.messages.sensors import ProfileError, SensorConfig, load_profile, profile_path

    try:
        return SensorConfig.from_parameters(load_profile(profile_path(profile)) if profile else {})
    except ProfileError as e:
        raise CliError(str(e)) from None


def profile_values(args) -> dict:
    """The segmenter parameters of `args.profile` ({} without one)."""
    if not getattr(args, 'profile', None):
        return {}
    from kroco_ros.messages.sensors import ProfileError, load_profile, profile_path

    try:
        return load_profile(profile_path(args.profile))
    except ProfileError as e:
        raise CliError(str(e)) from None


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

    values = {k: v for k, v in profile_values(args).items() if k in PARAMETERS}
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


def add_dataset_arguments(parser: argparse.ArgumentParser) -> None:
    """How a dataset is read (`load_windows`): its sample rate and what to do with an
    unusable entry; train and evaluate take them alike."""
    parser.add_argument('--rate', type=float, default=50.0, help='dataset sample rate [Hz]')
    parser.add_argument(
        '--skip-bad',
        action='store_true',
        help='skip unusable entries (listed with their reason) instead of refusing',
    )


def load_windows(path: str, rate: float, skip_bad: bool, quiet: bool = False):
    """Training windows of a dataset, or CliError naming the first unusable entry."""
    from kroco_ros.core.recognition.dataset import DatasetError, read_dataset
    from kroco_ros.core.recognition.training import windows_from_dataset

    try:
        ds = read_dataset(path, rate_hz=rate)
    except DatasetError as e:
        raise CliError(str(e)) from None
    tw = windows_from_dataset(ds)
    if tw.skipped:
        key, why = tw.skipped[0]
        if not skip_bad:
            raise CliError(
                f'{path}: /data/{key}: {why} ({len(tw.skipped)} of {tw.n_entries} '
                f'entries unusable; --skip-bad uses the rest)'
            )
        if not quiet:
            for key, why in tw.skipped:
                print(f'skipped {path}: /data/{key}: {why}')
    if len(tw) == 0:
        raise CliError(f'{path}: no usable contact windows in {tw.n_entries} entries')
    if len(set(tw.skills)) < 2:
        raise CliError(
            f'{path}: only one skill ({tw.skills[0]}) among its windows; '
            f'a classifier needs at least two'
        )
    return tw


@contextlib.contextmanager
def one_shot_node(name: str):
    """(node, executor) of a rclpy context of its own, for a command that asks a running
    graph something and ends; everything is shut down afterwards."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node(name, context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            yield node, ex
        finally:
            ex.shutdown()
            node.destroy_node()
    finally:
        ctx.try_shutdown()
