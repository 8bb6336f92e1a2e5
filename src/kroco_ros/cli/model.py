"""`kroco model info|rollback VERSION`: what a running classifier's model is, and a return
to an earlier version of it (the classifier's ~/get_model_info and ~/rollback_model
services, docs/contract.md). Exit 0 on an answer, 1 when the rollback is refused (the
reason is printed), 2 when no classifier answers in time."""

from __future__ import annotations

import argparse

from kroco_ros.cli import CliError
from kroco_ros.cli.options import one_shot_node


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest='action', required=True)
    for name, text in (
        ('info', "print the running classifier's model and corrections"),
        ('rollback', 'return the classifier to the training set of an earlier model version'),
    ):
        p = sub.add_parser(name, help=text)
        if name == 'rollback':
            p.add_argument(
                'version', type=int, help='a version `kroco model info` lists (0: no corrections)'
            )
        p.add_argument(
            '--node',
            default='kroco_classifier',
            help='the classifier node (default kroco_classifier)',
        )
        p.add_argument(
            '--wait', type=float, default=30.0, metavar='S', help='how long to wait (default 30 s)'
        )


def _call(node, ex, srv_type, name: str, request, wait: float):
    import time

    client = node.create_client(srv_type, name)
    deadline = time.monotonic() + wait
    if not client.wait_for_service(timeout_sec=wait):
        raise CliError(f'no {name} service after {wait:g} s; is the classifier running?')
    future = client.call_async(request)
    ex.spin_until_future_complete(future, timeout_sec=max(0.0, deadline - time.monotonic()))
    if not future.done():
        raise CliError(f'{name}: no answer within {wait:g} s')
    return future.result()


def _info_text(r) -> str:
    lines = [
        f'model version {r.model_version}: {len(r.skills)} skills ({", ".join(r.skills)}), '
        f'trained on {r.training_windows} windows ({r.trained_on})',
        f'corrections: {r.corrections_stored} stored, {r.corrections_in_model} in the model, '
        f'{r.damaged_rows} damaged rows',
        f'ask below confidence {r.ask_below:.2f}',
        f'versions to return to: {", ".join(map(str, r.versions))}',
    ]
    if r.retrain_failures:
        lines.append(f'{r.retrain_failures} retrainings failed; last: {r.last_retrain_error}')
    return '\n'.join(lines)


def run(args) -> int:
    from kroco_msgs.srv import GetModelInfo, RollbackModel

    if args.action == 'rollback' and not 0 <= args.version <= 0xFFFFFFFF:
        raise CliError(f'version {args.version} is not a uint32')
    with one_shot_node('kroco_model') as (node, ex):
        base = f'/{args.node.strip("/")}'
        if args.action == 'info':
            r = _call(
                node, ex, GetModelInfo, f'{base}/get_model_info', GetModelInfo.Request(), args.wait
            )
            print(_info_text(r))
            return 0
        request = RollbackModel.Request(model_version=args.version)
        r = _call(node, ex, RollbackModel, f'{base}/rollback_model', request, args.wait)
        if not r.ok:
            print(f'rollback to version {args.version} refused: {r.message}')
            return 1
        print(f'rolled back to version {args.version}: model version {r.model_version} now labels')
        return 0
