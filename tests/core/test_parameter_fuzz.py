"""Every node's parameter tables under random values (issue 20, items 3 and 7): values of
every ROS type (wrong types, NaN, infinities, negatives, huge numbers, empty and long
lists, long strings) for a few random parameters at a time. Each start-up check (the
node's `make` of nodes/params.py `node_tables`, and `kroco launch`'s check of a parameter
file section, nodes/param_files.py) either accepts the values, and then they are a
configuration the node can run with, or raises ValueError whose one line names a
parameter it was given: never another exception, never a traceback. The real nodes in
ROS: tests/ros/test_parameter_changes.py.

Derandomized, a fixed number of examples and no per-example deadline, as
tests/processes/test_bad_files.py."""

from __future__ import annotations

import math
import re
from collections import Counter

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kroco_ros.core.conditioning import Conditioner, ConditioningParams
from kroco_ros.core.gripper import FingerGripper
from kroco_ros.core.parameters import check_fields
from kroco_ros.core.recognition.stream import StreamSegmenter
from kroco_ros.core.skills import skill_id
from kroco_ros.messages.sensors import SensorConfig
from kroco_ros.nodes.param_files import check_node
from kroco_ros.nodes.params import node_tables

FUZZ = settings(
    max_examples=150,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)

# (node, scene): the driver's second table follows its scene.
NODES = [
    ('kroco_classifier', None),
    ('kroco_driver', 'skills'),
    ('kroco_driver', 'ballbox'),
    ('kroco_policy', None),
    ('kroco_executor', None),
    ('kroco_segmenter', None),
]

FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-2.0, 2.0),
    st.sampled_from([0.0, -0.0, 1e-9, -1.0, 0.5, 1.0, 60.0, 1e6, 1e300, -1e300, math.nan]),
)
INTS = st.one_of(
    st.integers(-(2**63), 2**63 - 1),
    st.integers(-3, 300),
    st.sampled_from([0, -1, 1, 2, 100_000, 100_001, 2**63 - 1, -(2**63)]),
)
WORDS = [
    *('', 'base', 'sensor', 'none', 'joint_states', 'gripper_state', 'reliable', 'best_effort'),
    *('skills', 'ballbox', 'kroco', 'real_arm', 'touch', 'press and slide', 'Hand-Over'),
    *('wrench', '/abs/topic', '~/private', '~', 'a//b', 'a/', '1abc', 'a b', '{node}/x'),
    *('/nonexistent/model.npz', 'x' * 5000, 'nul\x00byte', '\u00e9\u00e8', 'nan', '1e3'),
    'a' * 256,
    'a' * 257,
]
STRINGS = st.one_of(st.text(max_size=40), st.sampled_from(WORDS))
SCALARS = st.one_of(st.booleans(), INTS, FLOATS, STRINGS)
LISTS = st.one_of(
    st.lists(FLOATS, max_size=8),
    st.lists(INTS, max_size=8),
    st.lists(STRINGS, max_size=8),
    st.lists(st.booleans(), max_size=4),
    # Long ones made once: drawing them item by item is what would take the time.
    st.sampled_from([['touch'] * 1000, ['push'] * 1001, [0.0] * 2000, ['x' * 300] * 20]),
)
ANY = st.one_of(SCALARS, LISTS)


def _like(default):
    """Values of the default's ROS type: what ROS lets through to the node's checks."""
    if isinstance(default, list):
        return st.lists(_like(default[0]), max_size=8) | st.just(list(default))
    return {bool: st.booleans(), int: INTS, float: FLOATS, str: STRINGS}[type(default)]


def _tables(node, scene):
    return node_tables(node, {'scene': scene} if scene else {})


def _draw(data, table) -> dict:
    names = data.draw(st.lists(st.sampled_from(sorted(table)), min_size=1, max_size=3, unique=True))
    return {n: data.draw(st.one_of(_like(table[n]), ANY), label=n) for n in names}


def _named(e: ValueError, names) -> str:
    """The refusal's one line, which names one of `names` (the parameters drawn)."""
    text = str(e)
    assert '\n' not in text and len(text) < 700, text
    assert re.match(r'parameter \S+ = ', text), text
    assert any(re.search(rf'\b{re.escape(n)}\b', text) for n in names), (text, names)
    return text


def _runs(node: str, made) -> None:
    """A configuration that was accepted is one the node runs with."""
    if isinstance(made, SensorConfig):
        seg = StreamSegmenter(made.segmentation, join=made.join, epoch_ns=None)
        for k in range(50):
            ns = 10**9 + k * 2_000_000
            fz = 30.0 if 10 <= k < 40 else 0.0
            seg.add_gripper(ns, 0.5, 1)
            seg.add_wrench(ns, (0.0, 0.0, fz), (0.0, 0.0, 0.0))
            seg.add_pose(ns, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        seg.flush()
        seg.keyed_warnings()
        FingerGripper(made.fingers).update(0, list(made.fingers.joints), [0.01] * 16, [])
        assert set(made.topics) <= {'wrench', 'pose', 'gripper'}
    elif isinstance(made, ConditioningParams):
        cond = Conditioner(made)
        for k in range(20):
            cond(k * 1_000_000, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    else:
        check_fields(made)  # what it was built with stays allowed
        for skill in getattr(made, 'skills', ()):
            skill_id(skill)


@pytest.mark.parametrize(('node', 'scene'), NODES, ids=lambda x: str(x))
def test_random_values_are_taken_or_refused_in_one_line_naming_them(node, scene):
    seen: Counter[str] = Counter()

    @FUZZ
    @given(data=st.data())
    def check(data):
        tables = _tables(node, scene)
        k = data.draw(st.integers(0, len(tables) - 1), label='table')
        table, make, _ = tables[k]
        drawn = _draw(data, table)
        try:
            made = make({**table, **drawn})
        except ValueError as e:
            _named(e, drawn)
            seen['refused'] += 1
        else:
            _runs(node, made)
            seen['taken'] += 1

    check()
    assert seen['refused'] and seen['taken'], seen


@pytest.mark.parametrize(('node', 'scene'), NODES, ids=lambda x: str(x))
def test_a_file_section_is_taken_or_refused_in_one_line_naming_it(node, scene):
    """`kroco launch`'s check of what a parameter file gives a node: any type may come."""
    seen: Counter[str] = Counter()

    @FUZZ
    @given(data=st.data())
    def check(data):
        table = {k: v for t, _, _ in _tables(node, scene) for k, v in t.items()}
        drawn = _draw(data, table)
        if scene:
            drawn.setdefault('scene', scene)
        try:
            check_node(node, drawn)
        except ValueError as e:
            _named(e, drawn)
            seen['refused'] += 1
        else:
            seen['taken'] += 1

    check()
    assert seen['refused'] and seen['taken'], seen
