"""`kroco launch` and `kroco demo`: the three nodes as separate processes (`kroco launch
--conditioned-wrench`: and kroco-conditioner, conditioning as the segmenter does; `--foxglove`:
and kroco-foxglove, the graph live in Foxglove);
`kroco launch --policy MODEL`: the force-policy graph (the driver in the ball-in-box scene,
kroco-policy, and kroco-conditioner conditioning as the policy does: the teacher's haptic
channel); `kroco launch --execute PROGRAM`: the execution graph (the driver commanded,
kroco-executor running the task program: cli/launch_execute.py)."""

from __future__ import annotations

import argparse
import itertools
import os
import re
import tempfile
from pathlib import Path

from kroco_ros.cli import CliError
from kroco_ros.cli.launch_execute import add_execute_arguments
from kroco_ros.cli.options import add_profile_argument


def _default_params() -> str:
    here = Path(__file__).resolve().parents[3] / 'config' / 'kroco.yaml'
    if here.exists():
        return str(here)
    from ament_index_python.packages import get_package_share_directory

    return str(Path(get_package_share_directory('kroco_ros')) / 'config' / 'kroco.yaml')


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        '--params-file', help='ROS 2 parameter YAML for the nodes (default: config/kroco.yaml)'
    )
    p.add_argument(
        '--skills',
        nargs='+',
        metavar='SKILL',
        help="override the driver's sequence of skills to demonstrate",
    )
    p.add_argument('--rate', type=float, metavar='HZ', help="override the driver's sample rate")
    p.add_argument('--seed', type=int, help="override the driver's random seed")
    p.add_argument('--model', help="override the classifier's model file")
    add_profile_argument(
        p,
        help='sensor profile of a real arm or the simulator (config/profiles/NAME.yaml: '
        'franka, franka_ft, ur, sim; or a path); a profile without a kroco_driver section '
        'starts no simulated driver (docs/real_arms.md)',
    )
    p.add_argument(
        '--namespace', default='', metavar='NS', help='run the nodes in namespace NS (e.g. left)'
    )
    p.add_argument(
        '--max-restarts',
        type=int,
        default=5,
        metavar='N',
        help='restart a node that fails up to N times in a row, with back-off (0: never)',
    )
    p.add_argument(
        '--hang-timeout',
        type=float,
        default=30.0,
        metavar='S',
        help='kill (and restart) a node that stops answering for S seconds (0: off)',
    )


def add_arguments(p: argparse.ArgumentParser) -> None:
    _common(p)
    p.add_argument(
        '--watch', action='store_true', help='also print each recognised skill beside the truth'
    )
    p.add_argument(
        '--no-driver',
        action='store_true',
        help='start only segmenter and classifier (e.g. to replay a bag into them)',
    )
    p.add_argument(
        '--conditioned-wrench',
        action='store_true',
        help='also start kroco-conditioner: publishes conditioned_wrench (for a haptic '
        "device) conditioned with the segmenter's conditioning parameters from the same "
        'files (docs/conditioning.md)',
    )
    p.add_argument(
        '--foxglove',
        action='store_true',
        help='also start kroco-foxglove: the graph live in Foxglove (ws://127.0.0.1:8765 by '
        'default; its parameters in the kroco_foxglove section), corrections from it to the '
        'classifier (docs/live_view.md)',
    )
    p.add_argument(
        '--policy',
        metavar='MODEL',
        help='start the force-policy graph instead: the driver in the ball-in-box scene, '
        'kroco-policy running MODEL (kroco policy train) and kroco-conditioner publishing '
        "conditioned_wrench as MODEL conditions it (the teacher's haptic channel); it ends "
        'once the ball is out or the time cap passed (docs/policy.md)',
    )
    p.add_argument(
        '--ball-start',
        type=float,
        nargs=2,
        metavar=('X', 'Y'),
        help='with --policy: the initial ball position, fractions of the free half-width '
        '(default -0.8 -0.8)',
    )
    p.add_argument(
        '--hole-wall',
        type=int,
        choices=range(4),
        default=0,
        help='with a --policy taught in the walls task: the wall with the hole, 0 +x, 1 +y, '
        '2 -x, 3 -y (default 0); the driver runs the task the policy was taught in',
    )
    add_execute_arguments(p)


def add_demo_arguments(p: argparse.ArgumentParser) -> None:
    _common(p)
    p.add_argument(
        '--verbose',
        action='store_true',
        help="also show the nodes' informational log lines (default: warnings and each node's "
        'final report)',
    )


def _overrides(args) -> dict[str, list[str]]:
    from kroco_ros.core.skills import UnknownSkillError, skill_id

    driver, classifier = [], []
    if args.skills:
        try:
            skills = [skill_id(s) for s in args.skills]
        except UnknownSkillError as e:
            raise CliError(str(e)) from None
        driver += ['-p', 'skills:=[' + ','.join(skills) + ']']
    if args.rate is not None:
        from kroco_ros.nodes.params import TeachingDriverParams

        rate = TeachingDriverParams.ALLOWED['rate_hz']  # the teaching session's range
        if not rate.accepts(args.rate):
            raise CliError(f'--rate {args.rate:g}: must be {rate.what} [Hz]')
        driver += ['-p', f'rate_hz:={float(args.rate)}']
    if args.seed is not None:
        driver += ['-p', f'seed:={args.seed}']
    if args.model:
        from kroco_ros.core.recognition.model import SkillModel
        from kroco_ros.core.recognition.model_file import ModelError

        try:  # the one line here, not a classifier that fails after the graph is up
            SkillModel.load(args.model)
        except ModelError as e:
            raise CliError(f'--model {e}') from None
        classifier += ['-p', f'model_path:={Path(args.model).resolve()}']
    return {'driver': driver, 'segmenter': [], 'classifier': classifier}


def _policy_graph(args) -> dict[str, list[str]]:
    """The driver (scene:=ballbox, one run of the task) and kroco-policy, checked first."""
    from kroco_ros.core.policy.force_policy import ForcePolicy, PolicyError

    clash = [
        f'--{n.replace("_", "-")}'
        for n in ('skills', 'rate', 'model', 'profile', 'no_driver', 'watch')
        if getattr(args, n, None)
    ]
    if clash:
        raise CliError(f'--policy starts the ball-in-box graph: {", ".join(clash)} do not apply')
    try:  # the one line here, not a policy node that fails after the driver is up
        policy = ForcePolicy.load(args.policy)
    except PolicyError as e:
        raise CliError(f'--policy {e}') from None
    task = str(policy.meta.get('task', ''))  # the scene it was taught in (kroco policy train)
    from kroco_ros.nodes.params import BallBoxDriverParams

    start = args.ball_start if args.ball_start is not None else BallBoxDriverParams().ball_start
    if not all(-1.0 <= v <= 1.0 for v in start):
        raise CliError('--ball-start: two fractions in [-1, 1]')
    driver = ['-p', 'scene:=ballbox', '-p', 'exit_when_done:=true']
    driver += ['-p', f'ball_start:=[{float(start[0])}, {float(start[1])}]']
    if args.seed is not None:
        driver += ['-p', f'seed:={args.seed}']
    if task in ('corner', 'walls'):
        driver += ['-p', f'task:={task}']
    if task == 'walls':
        driver += ['-p', f'hole_wall:={args.hole_wall}']
    elif args.hole_wall:
        raise CliError('--hole-wall: the policy was not taught in the walls task')
    model = Path(args.policy).resolve()
    tare = ['-p', f'tare:=[{", ".join(repr(float(v)) for v in _sim_tare(args, task, start))}]']
    return {
        'driver': driver,
        'policy': ['-p', f'model_path:={model}', *tare],
        'conditioner': ['-p', f'policy_model_path:={model}', *tare],
    }


def _sim_tare(args, task: str, start) -> list[float]:
    """The simulated sensor's tare, as one tares a real one before the task (the empty
    box at home) and as the in-process runs do (sim/ballbox/runs.py): without it the
    policy took the sensor for zeroed with nothing mounted and acted on its bias (0.3 N,
    0.01 Nm per axis: in the walls task 0.63-0.99 s in-process against 0.65-0.75 s tared,
    issue 24 item 7). The driver's bias is its seed's; this builds that scene once, here."""
    from kroco_ros.sim.ballbox import walls
    from kroco_ros.sim.ballbox.runs import tare_reading
    from kroco_ros.sim.ballbox.spec import load_spec

    spec = load_spec()
    if task == 'walls':
        spec = walls.scene(spec, args.hole_wall)
    seed = args.seed if args.seed is not None else 0
    return [float(v) for v in tare_reading(spec, spec.start_xy(start), seed)]


def _params(args) -> str:
    path = args.params_file or _default_params()
    if not Path(path).is_file():
        raise CliError(f'--params-file {path}: no such file')
    return str(Path(path).resolve())


def run(args) -> int:
    return _run_graph(args, demo=False)


def run_demo(args) -> int:
    if not args.params_file:
        demo = Path(_default_params()).with_name('demo.yaml')
        args.params_file = str(demo) if demo.exists() else None
    return _run_graph(args, demo=True)


def _profile(name: str) -> tuple[str, bool]:
    """The profile's file, checked, and whether it configures a (simulated) driver."""
    from kroco_ros.messages.sensors import ProfileError, SensorConfig, load_profile, profile_path

    try:
        path = profile_path(name)
        SensorConfig.from_parameters(load_profile(path))
        import yaml

        has_driver = 'kroco_driver' in (yaml.safe_load(path.read_text()) or {})
    except ProfileError as e:
        raise CliError(str(e)) from None
    return str(path.resolve()), has_driver


def _run_graph(args, demo: bool) -> int:
    from kroco_ros.launch import StopOnSignal

    # Ctrl-C from here on, also during start-up, is a normal stop (exit 0).
    with StopOnSignal() as stop, tempfile.TemporaryDirectory(prefix='kroco-launch-') as tmp:
        return _supervised(args, demo, stop, tmp)


def _supervised(args, demo: bool, stop, workdir: str) -> int:
    from kroco_ros.launch import Launcher, RestartPolicy, graph_specs

    if args.max_restarts < 0 or not args.hang_timeout >= 0:
        raise CliError('--max-restarts and --hang-timeout must not be negative')
    params = _params(args)
    policy = getattr(args, 'policy', None)
    if policy is None and getattr(args, 'ball_start', None) is not None:
        raise CliError('--ball-start needs --policy')
    execute = getattr(args, 'execute', None)
    note = ''
    if execute:
        from kroco_ros.cli.launch_execute import execute_graph

        extra, note = execute_graph(args, workdir)
    else:
        from kroco_ros.cli.launch_execute import refuse_scene_options

        refuse_scene_options(args)
        extra = _policy_graph(args) if policy else _overrides(args)
    conditioned = not (policy or execute) and getattr(args, 'conditioned_wrench', False)
    if conditioned:
        extra['conditioner'] = []
    foxglove = getattr(args, 'foxglove', False)
    if foxglove:
        extra['foxglove'] = []
    if demo:
        extra['driver'] += ['-p', 'exit_when_done:=true', '-p', 'repeat:=false']
        if not args.verbose:
            from kroco_ros.launch import NODE_NAMES
            from kroco_ros.nodes.runner import report_logger_name

            for name in extra:  # warnings only, and each node's final report
                report = report_logger_name(NODE_NAMES[name], args.namespace)
                extra[name] += ['--log-level', 'warn', '--log-level', f'{report}:=info']
    no_driver = getattr(args, 'no_driver', False)
    if args.profile:
        profile, has_driver = _profile(args.profile)
        for name in extra:  # after the defaults: the profile's values win
            extra[name] += ['--params-file', profile]
        no_driver = no_driver or not has_driver
    if args.namespace.strip('/'):
        for name in extra:
            extra[name] += ['-r', f'__ns:=/{args.namespace.strip("/")}']
    nodes = ('segmenter', 'classifier') if no_driver else ('driver', 'segmenter', 'classifier')
    if policy:
        nodes = ('driver', 'policy', 'conditioner')
    elif execute:
        nodes = ('driver', 'executor')
    elif conditioned:
        nodes = (*nodes, 'conditioner')
        files = [params, *([profile] if args.profile else [])]
        extra['conditioner'] += _segmenter_conditioning(files, args.namespace)
    if foxglove:
        nodes = (*nodes, 'foxglove')
    _check_parameters([params, *([profile] if args.profile else [])], extra, nodes, args.namespace)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    launcher = Launcher(
        graph_specs(params, extra, nodes, args.namespace),
        # A program is not run again from its start, nor a scene rebuilt under it.
        policy=RestartPolicy(max_restarts=0 if execute else args.max_restarts),
        hang_timeout_s=args.hang_timeout,
    )
    watch = demo or getattr(args, 'watch', False)
    watcher = None
    code = 0
    try:
        watcher = _start_watcher(launcher.say, args.namespace) if watch else None
        if note:
            launcher.say(note)
        launcher.start(stop.event)
        if not stop.event.is_set():
            with_profile = f' and profile {args.profile}' if args.profile else ''
            launcher.say(
                f'[kroco] started {", ".join(nodes)} with {params}{with_profile}; Ctrl-C stops them'
            )
        done = launcher.supervise(stop.event)
        if done and not stop.event.is_set():
            ends = 'executor' if execute else 'driver'  # the node whose end is the graph's
            clean = (demo or policy or execute) and done.get(ends) == 0 and len(done) == 1
            if clean and demo:
                # The teacher is done: give the last window its 250 ms gap and label.
                stop.event.wait(2.0)
            elif not clean:
                launcher.say(
                    f'[kroco] {", ".join(f"{n} exited with {c}" for n, c in done.items())}; '
                    'stopping the rest'
                )
                code = 1
    finally:
        codes = launcher.stop()
        if watcher is not None:
            node, spin = watcher
            launcher.say(f'[kroco] {node.finish().summary()}')
            spin.close()
        if launcher.restarts:
            launcher.say(
                '[kroco] restarts: '
                + ', '.join(f'{n} {k}' for n, k in sorted(launcher.restarts.items()))
            )
        bad = {n: c for n, c in codes.items() if c not in (0, -2, -15, 130, 143)}
        if bad and code == 0 and not stop.event.is_set():
            # Say why the exit status is 1 (-9: it did not end within the stop's timeout).
            launcher.say(
                '[kroco] at the stop, '
                + ', '.join(f'{n} exited with {c}' for n, c in sorted(bad.items()))
            )
            code = 1
    return code


def _segmenter_conditioning(files: list[str], namespace: str) -> list[str]:
    """`-p` rules giving the conditioner the conditioning parameters the files give the
    segmenter (the profile's last: it wins), so the haptic channel renders what
    recognition conditions on; the same namespace's sections."""
    import json

    from kroco_ros.core.conditioning import PARAMETERS
    from kroco_ros.nodes.param_files import ParamFileError, read_param_file, sections

    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    values: dict[str, object] = {}
    for path in files:
        try:
            given = sections(read_param_file(path), f'{ns}/kroco_segmenter')
        except ParamFileError as e:
            raise CliError(f'--params-file {e}') from None
        values.update({k: v for k, v in given.items() if k in PARAMETERS})
    rules = []
    for k, v in values.items():
        rules += ['-p', f'{k}:={json.dumps(v)}']
    return rules


def _check_parameters(files: list[str], extra: dict[str, list[str]], nodes, namespace) -> None:
    """Each node's parameters from the files (the profile's last: it wins) and the `-p`
    overrides, checked as the node will check them (nodes/param_files.py): one line for
    all nodes refused, exit 2, before any starts."""
    import yaml

    from kroco_ros.launch import NODE_NAMES
    from kroco_ros.nodes.param_files import ParamFileError, check_node, read_param_file, sections

    try:
        docs = [(path, read_param_file(path)) for path in files]
    except ParamFileError as e:
        raise CliError(f'--params-file {e}') from None
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    problems = []
    for node in nodes:
        name = NODE_NAMES[node]
        values: dict[str, object] = {}
        source: dict[str, str] = {}
        for path, doc in docs:
            given = sections(doc, f'{ns}/{name}')
            values.update(given)
            source.update(dict.fromkeys(given, path))
        args = extra.get(node, [])
        for flag, rule in itertools.pairwise(args):
            if flag == '-p' and ':=' in rule:
                key, text = rule.split(':=', 1)
                values[key] = yaml.safe_load(text)
                source[key] = 'the command line'
        try:
            check_node(name, values)
        except ValueError as e:
            said = re.match(r'parameter (\S+) ', str(e))
            where = source.get(said.group(1), '') if said else ''
            problems.append(f'{name}: {e}' + (f' (in {where})' if where else ''))
    if problems:
        raise CliError('; '.join(problems))


def _start_watcher(say, namespace: str = ''):
    from kroco_ros.nodes.runner import SpinThread
    from kroco_ros.nodes.watch import Watcher

    spin = SpinThread()
    node = Watcher(say=say, context=spin.context, namespace='/' + namespace.strip('/'))
    spin.start(node)
    # Its subscriptions exist now and are matched by DDS discovery, not by spinning; the
    # driver's first annotation comes a demonstration after the graph is up.
    return node, spin
