"""Each node declares exactly the fields of its parameter dataclass (nodes/params.py) with
their defaults and ROS types, through `declare`, which also turns a wrongly typed value into
one readable ValueError. The segmenter's table: tests/ros/test_segmenter_node.py.

The real nodes are built in-process with their defaults (the classifier loads the shipped
model, about 2 s; the driver builds its scene and waits out its start delay, 1 s each).
"""

import dataclasses
import inspect
import tokenize

import numpy as np
import pytest

pytest.importorskip('rclpy')

from rclpy.parameter import Parameter

from kroco_ros.nodes import params as P
from support.rosutil import sweep_parameter_changes

DATACLASSES = [
    c
    for _, c in inspect.getmembers(P, inspect.isclass)
    if dataclasses.is_dataclass(c) and c.__module__ == P.__name__  # not the imported rules
]
# What each node declares in what order: the driver's second table follows its scene.
NODES = {
    'classifier': (P.ClassifierParams,),
    'driver': (P.DriverSceneParams, P.TeachingDriverParams),
    'driver_ballbox': (P.DriverSceneParams, P.BallBoxDriverParams),
    'policy': (P.PolicyParams,),
    'conditioner': (P.ConditionerParams,),  # and the conditioning's table (CONDITIONING)
    'executor': (P.ExecutorParams,),
}


def _ros(value):
    return list(value) if isinstance(value, tuple) else value


def _table(*classes) -> dict:
    return {f.name: _ros(f.default) for c in classes for f in dataclasses.fields(c)}


def _declared(node, context) -> dict:
    """The parameters `node` declares beyond those every node has: name -> Parameter."""
    import rclpy

    plain = rclpy.create_node('plain', context=context)
    try:
        names = set(node.list_parameters([], 0).names) - set(plain.list_parameters([], 0).names)
    finally:
        plain.destroy_node()
    return {p.name: p for p in node.get_parameters(sorted(names))}


def _assert_declares(declared: dict, table: dict) -> None:
    """Exactly the names of `table`, each of its default's ROS type and with its value."""
    assert set(declared) == set(table)
    for name, value in table.items():
        p = declared[name]
        assert p.type_ == Parameter.Type.from_parameter_value(value), name
        assert (list(p.value) if isinstance(value, list) else p.value) == value, name


def test_every_node_dataclass_is_covered_and_frozen():
    assert {c for classes in NODES.values() for c in classes} == set(DATACLASSES)
    for c in DATACLASSES:
        assert c.__dataclass_params__.frozen, c.__name__


def test_every_field_has_its_comment():
    """A field is one line `name: type = default  # what it is`: the one place it is told."""
    with open(inspect.getsourcefile(P)) as f:
        commented = {
            t.start[0] for t in tokenize.generate_tokens(f.readline) if t.type == tokenize.COMMENT
        }
    for c in DATACLASSES:
        src, first = inspect.getsourcelines(c)
        for f in dataclasses.fields(c):
            (k,) = [i for i, line in enumerate(src) if line.strip().startswith(f'{f.name}:')]
            assert first + k in commented, f'{c.__name__}.{f.name} has no comment'


@pytest.mark.parametrize('cls', DATACLASSES, ids=lambda c: c.__name__)
def test_declare_declares_every_field_with_its_default(ros_context, cls):
    import rclpy

    node = rclpy.create_node('declaring', context=ros_context)
    try:
        got = P.declare(node, cls)
        declared = _declared(node, ros_context)
    finally:
        node.destroy_node()
    assert got == cls()
    _assert_declares(declared, _table(cls))


def test_declare_takes_overrides_and_refuses_wrong_types_in_one_line(ros_context):
    import rclpy

    node = rclpy.create_node(
        'overridden',
        context=ros_context,
        parameter_overrides=[
            Parameter('tare', value=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
            Parameter('input_timeout_s', value=0.25),
        ],
    )
    try:
        got = P.declare(node, P.PolicyParams)
    finally:
        node.destroy_node()
    assert got == P.PolicyParams(tare=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0), input_timeout_s=0.25)
    for name, value, says in [
        ('input_timeout_s', 1, '= 1: must be a number with a decimal point, like its default 0.1'),
        ('tare', ['a'], r"= \['a'\]: must be a list of numbers with a decimal point"),
        ('model_path', 3, '= 3: must be a string'),
    ]:
        node = rclpy.create_node(
            'wrong', context=ros_context, parameter_overrides=[Parameter(name, value=value)]
        )
        try:
            with pytest.raises(ValueError, match=f'^parameter {name} {says}'):
                P.declare(node, P.PolicyParams)
        finally:
            node.destroy_node()


def test_the_dataclasses_own_checks_are_value_errors():
    with pytest.raises(
        ValueError, match=r"^parameter sensor_style = 'x': must be one of 'kroco', 'real_arm'$"
    ):
        P.TeachingDriverParams(sensor_style='x')
    with pytest.raises(
        ValueError,
        match=r'^parameter ball_start = \[0.0, 2.0\]: must be a list of 2 items, each a number '
        r'from -1 to 1; item 1 \(2.0\) is not$',
    ):
        P.BallBoxDriverParams(ball_start=(0.0, 2.0))


def _tiny_policy(path):
    from kroco_ros.core.conditioning import Payload
    from kroco_ros.core.policy.force_policy import Conditioning, ForcePolicy
    from kroco_ros.core.policy.hmm import fit_hmm

    rng = np.random.default_rng(0)
    seqs = [np.hstack([t, 4 * t]) for t in (rng.normal(0, 0.05, (100, 2)) for _ in range(2))]
    hmm, _ = fit_hmm(seqs, 2, seed=0)
    conditioning = Conditioning(Payload(), np.zeros((3, 3)), 20.0, 100.0, False)
    policy = ForcePolicy(
        hmm, ('torque.x', 'torque.y'), (5, 6), 7, conditioning, 1.0, 100.0, min_loglik=-20.0
    )
    policy.save(path)
    return path


def _make(kind: str, context, tmp_path, monkeypatch):
    if kind == 'classifier':
        from kroco_ros.nodes.classifier import Classifier

        monkeypatch.setenv('XDG_DATA_HOME', str(tmp_path))  # the default corrections store
        return Classifier(context=context), ()
    if kind == 'conditioner':
        from kroco_ros.nodes.conditioner import ConditionerNode

        return ConditionerNode(context=context), ()
    if kind == 'executor':
        from kroco_ros.core.execution import Move, Program, write_program
        from kroco_ros.nodes.executor import ExecutorNode

        path = tmp_path / 'move.yaml'
        write_program(path, Program([Move(np.array([0.5, 0.0, 0.1]), np.array([1.0, 0, 0, 0]))]))
        # program_path has no usable default: the one override, checked below.
        return ExecutorNode(
            context=context, parameter_overrides=[Parameter('program_path', value=str(path))]
        ), ('program_path', str(path))
    if kind == 'policy':
        from kroco_ros.nodes.policy import PolicyNode

        path = str(_tiny_policy(tmp_path / 'policy.npz'))
        # model_path has no usable default: the one override, checked below.
        return PolicyNode(
            context=context, parameter_overrides=[Parameter('model_path', value=path)]
        ), ('model_path', path)
    pytest.importorskip('pybullet')
    from kroco_ros.nodes.driver import Driver

    if kind == 'driver_ballbox':
        return Driver(context=context, parameter_overrides=[Parameter('scene', value='ballbox')]), (
            'scene',
            'ballbox',
        )
    return Driver(context=context), ()


# A valid value each node does not have, to set while it runs.
GOOD = {
    'classifier': ('window_cache_size', 300),
    'driver': ('rate_hz', 500.0),
    'driver_ballbox': ('ball_start', [0.5, 0.5]),
    'policy': ('input_timeout_s', 0.2),
    'conditioner': ('frame_id', 'world'),
    'executor': ('max_force_n', 30.0),
}


@pytest.mark.parametrize('kind', sorted(NODES))
def test_the_node_declares_its_dataclass(ros_context, tmp_path, monkeypatch, kind):
    """... and, while it runs, refuses a change of any of them (support/rosutil.py)."""
    node, override = _make(kind, ros_context, tmp_path, monkeypatch)
    try:
        declared = _declared(node, ros_context)
        sweep_parameter_changes(node, GOOD[kind])
    finally:
        node.close()
        node.destroy_node()
    table = _table(*NODES[kind])
    if kind == 'conditioner':  # the segmenter's conditioning table, shared
        from kroco_ros.core.conditioning import PARAMETERS

        table.update(PARAMETERS)
    if override:
        name, value = override
        assert declared[name].value == value
        table[name] = value
    _assert_declares(declared, table)
