"""`kroco policy ...`: learn the ball-in-box task from demonstrations and reproduce it
(force-domain LfD paper): simulate demonstrations, rank the wrench components by mutual
information, train the HMM policy, run it once, evaluate it like the paper's Fig. 6.

The live graph: `kroco-driver --ros-args -p scene:=ballbox` and
`kroco-policy --ros-args -p model_path:=POLICY.npz` (docs/policy.md).
"""

from __future__ import annotations

import argparse

from . import CliError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest='policy_command', metavar='STEP', required=True)
    p = sub.add_parser('simulate', help='demonstrations by the scripted teacher (HDF5)')
    p.set_defaults(policy_step=_simulate)
    p.add_argument('-o', '--output', required=True, help='demonstrations file to write (.h5)')
    p.add_argument('--per-start', type=int, default=3, help='demonstrations per start position')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--bag', help='also write them as a rosbag2 recording to this directory')
    _task_argument(p)
    p.add_argument(
        '--scenes',
        type=int,
        default=0,
        help='--task walls: the first N of its 24 trained scenes (default: all)',
    )
    p = sub.add_parser('from-bag', help='demonstrations from a rosbag2 recording of teaching')
    p.set_defaults(policy_step=_from_bag)
    p.add_argument('bag', help='recording with wrench, pose, joint_states, joint_velocity_commands')
    p.add_argument('-o', '--output', required=True, help='demonstrations file to write (.h5)')
    p.add_argument(
        '--gap',
        type=float,
        default=1.0,
        help='a pause of the wrench stream longer than this [s] ends a demonstration',
    )
    p.add_argument(
        '--payload',
        help='payload file of the held payload (kroco calibrate-payload; its inertia counts '
        "as zero); default: the ball-in-box scene's box",
    )
    p = sub.add_parser('rank', help='mutual information of each wrench component (Fig. 3)')
    p.set_defaults(policy_step=_rank)
    p.add_argument('demonstrations')
    p.add_argument('--figure', help='write the torque map (Fig. 3-like) to this .png')
    p = sub.add_parser('train', help='fit the ergodic HMM and save the policy (.npz)')
    p.set_defaults(policy_step=_train)
    p.add_argument('demonstrations')
    p.add_argument('-o', '--output', required=True, help='policy file to write (.npz)')
    p.add_argument(
        '--inputs',
        default='auto',
        help="wrench components to use, e.g. torque.x,torque.y; 'auto' (default): the --top-k "
        'most informative by mutual information while the teacher acts (docs/policy.md)',
    )
    p.add_argument('--top-k', type=int, default=2, help="inputs 'auto' chooses (default 2)")
    p.add_argument('--joints', default='', help='joints it commands (default: those that moved)')
    p.add_argument(
        '--states',
        default='auto',
        help="HMM states; 'auto' (default): the number from 2 to 8 of least BIC",
    )
    p.add_argument('--figure', help='write the states (Fig. 4-like) to this .png')
    p = sub.add_parser('run', help='run a policy once in the simulated scene, in-process')
    p.set_defaults(policy_step=_run)
    p.add_argument('policy')
    p.add_argument(
        '--start',
        type=float,
        nargs=2,
        default=(-0.8, -0.8),
        metavar=('X', 'Y'),
        help='initial ball position, fractions of the free half-width',
    )
    p.add_argument('--cap', type=float, default=60.0, help='time cap [s]')
    p.add_argument('--seed', type=int, default=0)
    p = sub.add_parser('evaluate', help='teacher, policy and random motion (Fig. 6)')
    p.set_defaults(policy_step=_evaluate)
    p.add_argument('policy')
    p.add_argument('--random', type=int, default=50, help='untrained random start positions')
    p.add_argument('--cap', type=float, help='time cap [s] (default: 60, --task walls 4)')
    p.add_argument('--seed', type=int, default=7)
    p.add_argument('--figure', help='write the time bars (Fig. 6-like) to this .png')
    _task_argument(p, "default: the policy's, as its demonstrations were simulated")
    p.add_argument('--scenes', type=int, default=20, help='--task walls: untrained scenes')
    p.add_argument('--trials', type=int, default=5, help='--task walls: per scene and method')
    p.add_argument(
        '--search',
        type=int,
        nargs=2,
        default=(0, 0),
        metavar=('RANDOM', 'LOCAL'),
        help='--task walls: search the best open-loop sequence with this many random and '
        'local tries on the trained scenes (bench_policy_walls.py: 40 30, a quarter of an '
        'hour); default 0 0: no open-loop baseline',
    )


TASKS = ('corner', 'walls')


def _task_argument(p: argparse.ArgumentParser, default: str = 'default: corner') -> None:
    p.add_argument(
        '--task',
        choices=TASKS,
        help="the ball-in-box task: 'corner', the paper's box (the hole in a corner), or "
        "'walls', the hole in an unknown wall, a ramp to it (docs/policy.md); " + default,
    )


def run(args) -> int:
    return args.policy_step(args)


def _spec():
    from ..sim.ballbox.spec import load_spec

    return load_spec()


def _read(path):
    from ..core.policy.force_policy import PolicyError, read_demonstrations

    try:
        return read_demonstrations(path)
    except PolicyError as e:
        raise CliError(str(e)) from None


def _load(path):
    from ..core.policy.force_policy import ForcePolicy, PolicyError

    try:
        return ForcePolicy.load(path)
    except PolicyError as e:
        raise CliError(str(e)) from None


def _simulate(args) -> int:
    from ..core.policy.force_policy import write_demonstrations
    from ..sim.ballbox import evaluation as pe
    from ..sim.robot import JOINT_NAMES

    spec = _spec()
    if args.per_start < 1:
        raise CliError('--per-start must be at least 1')
    task = args.task or 'corner'
    if task == 'walls':
        runs, attrs, spec = _teach_walls(spec, args)
    else:
        runs = pe.teach(spec, per_start=args.per_start, seed=args.seed)
        attrs = [{'start': r.start, 'success': r.success, 'time_out': r.time_out} for r in runs]
    meta = {
        'payload': pe.payload_of(spec).to_dict(),
        'inertia': pe.inertia_of(spec).tolist(),
        'rate_hz': spec.sample_hz,
        'joint_names': list(JOINT_NAMES[:7]),
        'task': task,
        'source': f'kroco policy simulate (ball-in-box scene, task {task}, scripted teacher)',
    }
    demos = [pe.as_demonstration(r) for r in runs]
    write_demonstrations(args.output, demos, attrs, meta)
    ok = sum(r.success for r in runs)
    if not runs:
        raise CliError('no demonstration got the ball out')
    print(f'{len(runs)} demonstrations ({ok} got the ball out) written to {args.output}')
    if args.bag:
        from ..bags.demonstrations import write_bag_demonstrations
        from ..bags.errors import BagWriteError

        try:
            write_bag_demonstrations(args.bag, demos, meta['joint_names'])
        except (BagWriteError, OSError) as e:
            raise CliError(str(e)) from None
        print(f'and as a recording in {args.bag}')
    return 0 if ok == len(runs) else 1


def _teach_walls(spec, args):
    """The felt-wrench teacher in the walls task's trained scenes (the first --scenes);
    a demonstration that did not get the ball out is left out, as the bench does."""
    from ..sim.ballbox import trials as tr
    from ..sim.ballbox import walls

    n = args.scenes or len(walls.TRAINED)
    if not 1 <= n <= len(walls.TRAINED):
        raise CliError(f'--scenes: 1 to {len(walls.TRAINED)}')
    scenes = walls.TRAINED[:n]
    runs = tr.teach(spec, per_scene=args.per_start, seed=args.seed, scenes=scenes)
    kept = list(zip(runs, [sc for sc in scenes for _ in range(args.per_start)]))
    ok = [(r, sc) for r, sc in kept if r.success]
    if len(ok) < len(kept):
        print(f'{len(kept) - len(ok)} demonstrations did not get the ball out: left out')
    attrs = [
        {'scene': list(sc), 'start': r.start, 'success': True, 'time_out': r.time_out}
        for r, sc in ok
    ]
    # The walls task's box (its mount), whichever wall: the conditioning is the same.
    return [r for r, _ in ok], attrs, walls.scene(spec, 0)


def _from_bag(args) -> int:
    import numpy as np

    from ..bags.demonstrations import BagDemonstrationError, read_bag_demonstrations
    from ..bags.errors import BagError
    from ..core.conditioning import Payload, PayloadError
    from ..core.policy.force_policy import write_demonstrations
    from ..sim.ballbox import evaluation as pe

    try:
        demos, rate = read_bag_demonstrations(args.bag, gap_s=args.gap)
    except (BagDemonstrationError, BagError) as e:
        raise CliError(str(e)) from None
    spec = _spec()
    if args.payload:
        try:
            payload = Payload.load(args.payload)
        except PayloadError as e:
            raise CliError(str(e)) from None
        inertia = np.zeros((3, 3))  # a calibrated payload is a point mass at its centre
    else:
        payload, inertia = pe.payload_of(spec), pe.inertia_of(spec)
    meta = {
        'payload': payload.to_dict(),
        'inertia': inertia.tolist(),
        'rate_hz': rate,
        'source': f'recording {args.bag}',
    }
    write_demonstrations(args.output, demos, None, meta)
    print(
        f'{len(demos)} demonstrations ({sum(len(d.t) for d in demos)} samples at {rate:.0f} Hz) '
        f'written to {args.output}'
    )
    return 0


def _conditioning(meta: dict):
    import numpy as np

    from ..core.conditioning import Payload, PayloadError
    from ..core.policy.force_policy import Conditioning

    if 'payload' not in meta or 'rate_hz' not in meta:
        raise CliError('the demonstrations file names no payload or sample rate')
    try:
        payload = Payload.from_dict(meta['payload'])
    except PayloadError as e:
        raise CliError(f'the demonstrations file: {e}') from None
    inertia = np.array(meta.get('inertia', np.zeros((3, 3))), dtype=float).reshape(3, 3)
    return Conditioning(payload, inertia, 5.0, float(meta['rate_hz']))


def _rank(args) -> int:
    import numpy as np

    from ..core.policy.ranking import WRENCH_NAMES, rank_inputs

    demos, attrs, meta = _read(args.demonstrations)
    cond = _conditioning(meta)
    conditioned = [cond.apply(d) for d in demos]
    mi = rank_inputs(np.concatenate(conditioned), np.concatenate([d.joint_position for d in demos]))
    print('mutual information with the joint positions (mean over the joints that moved):')
    for name, v in sorted(zip(WRENCH_NAMES, mi), key=lambda x: -x[1]):
        print(f'  {name:9s} {v:.3f} nats')
    if args.figure:
        from ..sim.ballbox.evaluation import plot_torques, start_label

        spec = _spec()
        labels = [start_label(a['start'], spec) if 'start' in a else 'recorded' for a in attrs]
        plot_torques(conditioned, labels, args.figure)
        print(f'torque map written to {args.figure}')
    return 0


def _train(args) -> int:
    import numpy as np

    from ..core.policy.force_policy import train
    from ..core.policy.ranking import WRENCH_NAMES

    demos, _, meta = _read(args.demonstrations)
    inputs: tuple[str, ...] | int
    if args.inputs == 'auto':
        if not 1 <= args.top_k <= len(WRENCH_NAMES):
            raise CliError(f'--top-k must be 1 to {len(WRENCH_NAMES)}, got {args.top_k}')
        inputs = args.top_k
    else:
        inputs = tuple(s.strip() for s in args.inputs.split(',') if s.strip())
        bad = [s for s in inputs if s not in WRENCH_NAMES]
        if bad or not inputs:
            names = ', '.join(WRENCH_NAMES)
            raise CliError(f"--inputs: unknown {bad or inputs}; 'auto' or some of {names}")
    states: int | range
    try:
        states = range(2, 9) if args.states == 'auto' else int(args.states)
    except ValueError:
        raise CliError(f"--states: 'auto' or a number, got {args.states!r}") from None
    n_joints = demos[0].command.shape[1]
    if args.joints:
        try:
            joints = tuple(int(j) for j in args.joints.split(','))
        except ValueError:
            raise CliError(f'--joints: not a list of joint indices: {args.joints}') from None
        if any(not 0 <= j < n_joints for j in joints):
            raise CliError(f'--joints: indices must be in 0..{n_joints - 1}')
    else:
        cmd = np.concatenate([d.command for d in demos])
        joints = tuple(int(j) for j in np.flatnonzero(np.any(cmd != 0, axis=0)))
        if not joints:
            raise CliError('no joint was commanded in the demonstrations')
    if isinstance(states, int) and states < 1:
        raise CliError('--states must be at least 1')
    spec = _spec()
    policy = train(
        demos,
        _conditioning(meta),
        inputs,
        joints,
        n_states=states,
        velocity_limit=spec.velocity_limit,
        acceleration_limit=spec.acceleration_limit,
    )
    policy.meta['task'] = str(meta.get('task', 'corner'))  # what evaluate runs by default
    policy.save(args.output)
    m = policy.meta
    if 'input_ranking' in m:
        ranked = sorted(m['input_ranking'].items(), key=lambda x: -x[1])
        print(
            'inputs by mutual information while the teacher acts: '
            + ', '.join(f'{n} {v:.3f}' for n, v in ranked)
        )
    if 'states_bic' in m:
        print('states by BIC: ' + ', '.join(f'{k}: {v:.0f}' for k, v in m['states_bic'].items()))
    print(
        f'policy written to {args.output}: {m["n_states"]} states, inputs '
        f'{", ".join(policy.inputs)}, '
        f'joints {list(joints)}, {m["demonstrations"]} demonstrations, {m["samples"]} samples, '
        f'{m["baum_welch_iterations"]} Baum-Welch iterations'
    )
    if args.figure:
        from ..sim.ballbox.evaluation import plot_states

        plot_states(policy, demos, args.figure)
        print(f'states written to {args.figure}')
    return 0


def _run(args) -> int:
    from ..sim.ballbox import evaluation as pe
    from ..sim.ballbox.runs import run as run_scene

    policy = _load(args.policy)
    spec = _spec()
    if not all(-1.0 <= v <= 1.0 for v in args.start):
        raise CliError('--start: fractions in [-1, 1]')
    r = run_scene(
        spec,
        spec.start_xy(args.start),
        pe.PolicyController(policy),
        seed=args.seed,
        time_cap=args.cap,
    )
    if r.success:
        print(f'the ball is out after {r.time_out:.2f} s')
        return 0
    print(f'the ball is still in the box after {args.cap:g} s')
    return 1


def _evaluate(args) -> int:
    from ..sim.ballbox import evaluation as pe

    policy = _load(args.policy)
    spec = _spec()
    task = args.task or str(policy.meta.get('task', 'corner'))
    if task == 'walls':
        return _evaluate_walls(spec, policy, args)
    cap = 60.0 if args.cap is None else args.cap
    res = pe.evaluate(spec, policy, n_random=args.random, time_cap=cap, seed=args.seed)
    for line in pe.report(res, spec):
        print(line)
    if args.figure:
        pe.plot_times(res, spec, args.figure)
        print(f'time bars written to {args.figure}')
    return 0


def _evaluate_walls(spec, policy, args) -> int:
    """The walls task's trials (sim/ballbox/trials.py): every method in untrained scenes,
    the table and the goals, as bench/bench_policy_walls.py prints them."""
    import numpy as np

    from ..sim.ballbox import trials as tr
    from ..sim.ballbox import walls

    if args.scenes < 1 or args.trials < 1:
        raise CliError('--scenes and --trials must be at least 1')
    cap = 4.0 if args.cap is None else args.cap
    open_loop = None
    if sum(args.search) > 0:
        demos = [
            tr.scene_run(s, sc, tr.teacher(s, i), i)
            for i, sc in enumerate(walls.TRAINED)
            for s in [tr.noisy(spec, sc, None)]
        ]
        times = {i: r.time_out if r.success else cap for i, r in enumerate(demos)}
        n_random, n_local = args.search
        open_loop, (hits, _) = tr.search_open_loop(spec, times, n_random, n_local, seed=args.seed)
        print(f'open-loop search: best {hits}/{len(walls.TRAINED)} trained scenes within 1.5x')
    scenes = walls.scene_starts(args.scenes, np.random.default_rng([args.seed, 11]))
    trials = tr.evaluate(spec, policy, scenes, args.trials, cap, args.seed, open_loop)
    print(f'walls task: {args.scenes} untrained scenes x {args.trials} trials, cap {cap:g} s')
    for line in tr.report_lines(tr.summary(trials)):
        print(line)
    return 0
