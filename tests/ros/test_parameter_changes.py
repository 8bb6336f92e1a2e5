"""Parameters of real nodes in-process (issue 20, items 3 and 7): a value set while the node
runs (its SetParameters service, `ros2 param set`) is refused with the reason and the
node keeps the one it has, whether the value is bad or good (the nodes read their
parameters at start-up); the segmenter built from random overrides starts or ends with
one line naming a parameter; arguments rclpy cannot parse are one line and exit 2 with
nothing from rcl. The per-node sweep over every parameter: test_node_parameters.py; the
tables themselves under random values: tests/core/test_parameter_fuzz.py."""

from __future__ import annotations

import re
from collections import Counter

import pytest

pytest.importorskip('rclpy')

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from kroco_ros.core.parameters import _TOPIC, TopicName
from kroco_ros.messages.sensors import PARAMETERS as SENSORS
from kroco_ros.nodes import runner
from kroco_ros.nodes.params import READ_AT_START
from kroco_ros.nodes.segmenter import Segmenter
from support.rosutil import spin_until, sweep_parameter_changes

FUZZ = settings(
    max_examples=40,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
VALUES = st.one_of(
    st.booleans(),
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=30),
    st.sampled_from(['', 'none', 'sensor', 'x' * 5000, 'a//b', '~/w']),
    st.lists(st.floats(allow_nan=True), min_size=1, max_size=6),
    st.lists(st.text(max_size=10), min_size=1, max_size=4),
    st.lists(st.integers(-5, 5), min_size=1, max_size=4),
)


def _like(default):
    """Values of the default's ROS type, which ROS lets through to the node's checks."""
    if isinstance(default, list):
        return st.lists(_like(default[0]), min_size=1, max_size=5) | st.just(default)
    return {
        bool: st.booleans(),
        int: st.integers(-3, 10**6) | st.integers(-(2**63), 2**63 - 1),
        float: st.floats(-2.0, 70.0) | st.floats(allow_nan=True, allow_infinity=True),
        str: st.sampled_from(['base', 'sensor', 'none', 'joint_states', 'wrench', 'a//b', ''])
        | st.text(max_size=20),
    }[type(default)]


@pytest.fixture
def segmenter(ros_context):
    """The segmenter and a client of its SetParameters service, spun by one executor."""
    import rclpy

    seg = Segmenter(context=ros_context)
    peer = rclpy.create_node('peer', context=ros_context)
    client = peer.create_client(SetParameters, '/kroco_segmenter/set_parameters')
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(seg)
    ex.add_node(peer)
    assert spin_until(ex, client.service_is_ready)
    yield seg, client, ex
    ex.shutdown()
    peer.destroy_node()
    seg.destroy_node()


def _set(client, ex, **values):
    """The service's results for setting `values`, one a parameter."""
    request = SetParameters.Request(
        parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
    )
    future = client.call_async(request)
    assert spin_until(ex, future.done)
    return [(r.successful, r.reason) for r in future.result().results]


def test_set_parameters_refuses_with_the_reason_and_the_node_keeps_its_value(segmenter):
    seg, client, ex = segmenter
    assert _set(client, ex, max_pending=-5) == [
        (False, 'parameter max_pending = -5: must be an integer from 1 to 100000')
    ]
    assert _set(client, ex, max_pending=6000) == [
        (False, f'parameter max_pending = 6000: {READ_AT_START}')
    ]
    assert _set(client, ex, max_pending=5000) == [(True, '')]  # the value it has
    ((ok, reason),) = _set(client, ex, max_pending='many')  # ROS's own type check
    assert not ok and 'Wrong parameter type' in reason
    ((ok, reason),) = _set(client, ex, filter_cutoff_hz=20.0)  # refused with its rate
    assert not ok and reason.startswith('parameter filter_cutoff_hz = 20.0: must be 0 while')
    assert _set(client, ex, use_sim_time=True) == [(True, '')]  # rclpy's, applied live
    assert seg.get_parameter('max_pending').value == 5000
    assert seg.get_parameter('filter_cutoff_hz').value == 0.0
    assert seg.stream.max_pending == 5000
    # Which allows what: `ros2 param describe` shows it.
    assert seg.describe_parameter('max_pending').additional_constraints == (
        'an integer from 1 to 100000'
    )


def test_every_segmenter_parameter_refuses_changes(segmenter):
    sweep_parameter_changes(segmenter[0], ('max_pending', 6000))


def test_two_parameters_set_together_are_checked_together(segmenter):
    """A cutoff and the rate it needs, set atomically: good together, so refused only as
    read at start-up; the node keeps both."""
    seg, _, _ = segmenter
    result = seg.set_parameters_atomically(
        [Parameter('filter_cutoff_hz', value=20.0), Parameter('filter_rate_hz', value=1000.0)]
    )
    assert not result.successful and result.reason.endswith(READ_AT_START)
    assert seg.get_parameter('filter_rate_hz').value == 0.0


def test_random_sets_are_refused_in_one_line_and_change_nothing(segmenter):
    seg, _, _ = segmenter
    names = sorted(SENSORS)
    before = {n: seg.get_parameter(n).value for n in names}
    seen: Counter[str] = Counter()

    @FUZZ
    @given(data=st.data())
    def check(data):
        name = data.draw(st.sampled_from(names))
        value = data.draw(_like(SENSORS[name]) | VALUES, label='value')
        (result,) = seg.set_parameters([Parameter(name, value=value)])
        same = Parameter(name, value=value).type_ == seg.get_parameter(name).type_ and (
            value == before[name] or (isinstance(value, list) and value == list(before[name]))
        )
        if same:
            assert result.successful
            return
        assert not result.successful
        assert '\n' not in result.reason
        if result.reason.startswith('Wrong parameter type'):
            seen['wrong type'] += 1
        else:
            assert re.match(r'parameter \S+ = .*: ', result.reason), result.reason
            seen['read at start-up' if result.reason.endswith(READ_AT_START) else 'bad'] += 1

    check()
    assert {n: seg.get_parameter(n).value for n in names} == before
    assert len(seen) == 3, seen


def test_the_segmenter_from_random_overrides_starts_or_names_what_it_refuses(ros_context):
    seen: Counter[str] = Counter()

    @FUZZ
    @given(data=st.data())
    def check(data):
        names = data.draw(st.lists(st.sampled_from(sorted(SENSORS)), min_size=1, max_size=3))
        values = {n: data.draw(_like(SENSORS[n]) | VALUES, label=n) for n in names}
        overrides = [Parameter(k, value=v) for k, v in values.items()]
        try:
            node = Segmenter(context=ros_context, parameter_overrides=overrides)
        except ValueError as e:
            text = str(e)
            assert '\n' not in text and re.match(r'parameter \S+ = ', text), text
            assert any(n in text for n in values), (text, values)
            seen['refused'] += 1
        else:
            node.destroy_node()
            seen['started'] += 1

    check()
    assert seen['refused'] and seen['started'], seen


@settings(max_examples=100, deadline=None, database=None, derandomize=True)
@given(name=st.from_regex(_TOPIC, fullmatch=True).filter(lambda s: len(s) <= 200))
def test_a_topic_name_we_take_is_one_ros_takes(name):
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name

    assert TopicName().accepts(name)
    validate_full_topic_name(expand_topic_name(name, 'kroco_segmenter', '/'))


@pytest.mark.parametrize(
    ('content', 'says'),
    [
        (
            'kroco_segmenter:\n  ros__parameters:\n    force_threshold: [1, 2\n',
            "is not YAML: expected ',' or ']', but got '<stream end>' (line 4, column 1)",
        ),
        ('- a\n- b\n', 'is no ROS parameter file: '),
        (None, ': no such file'),
    ],
)
def test_a_params_file_rclpy_cannot_parse_is_one_line_and_exit_2(tmp_path, capfd, content, says):
    path = tmp_path / 'p.yaml'
    if content is not None:
        path.write_text(content)
    with pytest.raises(SystemExit) as e:
        runner._init('kroco-segmenter', ['x', '--ros-args', '--params-file', str(path)])
    assert e.value.code == 2
    out, err = capfd.readouterr()
    assert err == ''  # rcl's own "Failed to parse global arguments" held back
    (line,) = out.splitlines()
    assert line.startswith(f'kroco-segmenter: error: params file {path}') and says in line, line


def test_a_broken_override_rule_is_one_line(capfd):
    with pytest.raises(SystemExit):
        runner._init('kroco-classifier', ['x', '--ros-args', '-p', 'window_cache_size:=[1'])
    out, err = capfd.readouterr()
    assert err == ''
    assert out.strip() == (
        "kroco-classifier: error: --ros-args: Couldn't parse parameter override rule: "
        "'-p window_cache_size:=[1'. Error: Error parsing an event"
    )
