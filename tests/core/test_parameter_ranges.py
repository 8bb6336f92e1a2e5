"""What each parameter allows (core/parameters.py, the ALLOWED tables; issue 20 item 3):
every parameter of every node says it, the reported failures are one line each, the
shipped files and every default pass, and `kroco launch`'s check of a parameter file
finds the sections ROS gives a node. The random values: test_parameter_fuzz.py."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from kroco_ros.core.parameters import ParameterError, TopicName, shown_value
from kroco_ros.nodes import params as P
from kroco_ros.nodes.param_files import ParamFileError, check_node, read_param_file, sections

ROOT = Path(__file__).resolve().parents[2]
NODES = ['kroco_classifier', 'kroco_driver', 'kroco_executor', 'kroco_policy', 'kroco_segmenter']
FILES = sorted([*(ROOT / 'config').glob('*.yaml'), *(ROOT / 'config').glob('profiles/*.yaml')])


def _all_tables():
    for node in NODES:
        scenes = ('skills', 'ballbox') if node == 'kroco_driver' else (None,)
        for scene in scenes:
            yield node, P.node_tables(node, {'scene': scene} if scene else {})


def test_every_parameter_of_every_node_says_what_it_allows():
    for node, tables in _all_tables():
        for table, make, allowed in tables:
            assert set(allowed) == set(table), node
            assert all(allowed.values()), node
            make(dict(table))  # the defaults are allowed


def _refused(node: str, **values) -> str:
    with pytest.raises(ValueError, match=r'^parameter ') as e:
        check_node(node, values)
    text = str(e.value)
    assert '\n' not in text
    return text


def test_the_reported_failures_are_one_line_each():
    # A word for a number in a parameter file: one line, not a traceback.
    assert _refused('kroco_segmenter', force_threshold='two') == (
        "parameter force_threshold = 'two': must be a number with a decimal point, "
        'like its default 2.0'
    )
    # A cache of -5 started and crashed on the first window; 0 refused every correction.
    for size in (-5, 0, 100_001):
        assert _refused('kroco_classifier', window_cache_size=size) == (
            f'parameter window_cache_size = {size}: must be an integer from 1 to 100000'
        )
    check_node('kroco_classifier', {'window_cache_size': 100_000})
    check_node('kroco_classifier', {'window_cache_size': 1})


@pytest.mark.parametrize(
    ('node', 'values', 'says'),
    [
        ('kroco_segmenter', {'gap_s': math.nan}, 'gap_s = nan: must be a number from 0 to 60'),
        ('kroco_segmenter', {'max_force_n': math.inf}, 'max_force_n = inf: must be a number above 0'),
        ('kroco_segmenter', {'max_pending': 10**9}, 'max_pending = 1000000000: must be an integer from 1 to 100000'),
        ('kroco_segmenter', {'min_duration_s': 61.0, 'max_window_s': 60.0}, 'min_duration_s = 61.0: must be below max_window_s (60)'),
        ('kroco_segmenter', {'pose_tolerance_s': 2.0}, 'clock_jump_s = 1.0: must be more than pose_tolerance_s (2)'),
        ('kroco_segmenter', {'wrench_topic': 'a//b'}, "wrench_topic = 'a//b': must be a ROS topic name"),
        ('kroco_segmenter', {'gripper_source': 'fingers'}, "gripper_source = 'fingers': must be one of 'gripper_state', 'joint_states', 'none'"),
        ('kroco_segmenter', {'gripper_joints': ['']}, "gripper_joints = ['']: must be a list of 1 to 16 items, each a non-empty string"),
        ('kroco_segmenter', {'sensor_orientation': [0.0, 0.0, 0.0, 0.5]}, 'sensor_orientation = [0.0, 0.0, 0.0, 0.5]: must be a unit quaternion'),
        ('kroco_segmenter', {'filter_cutoff_hz': 600.0, 'filter_rate_hz': 1000.0}, 'filter_cutoff_hz = 600.0: must be below half of filter_rate_hz'),
        ('kroco_segmenter', {'filter_cutoff_hz': 20.0}, 'filter_cutoff_hz = 20.0: must be 0 while filter_rate_hz'),
        ('kroco_segmenter', {'filter_order': 0}, 'filter_order = 0: must be an integer from 1 to 10'),
        ('kroco_segmenter', {'compensate_payload': True}, 'compensate_payload = True: needs a payload_file'),
        ('kroco_segmenter', {'compensate_payload': True, 'payload_file': '/nonexistent.yaml'}, "payload_file = '/nonexistent.yaml': cannot read payload file"),
        ('kroco_driver', {'rate_hz': 10.0}, 'rate_hz = 10.0: must be a number from 50 to 1000'),
        ('kroco_driver', {'rate_hz': 250}, 'rate_hz = 250: must be a number with a decimal point, like its default 250.0'),
        ('kroco_driver', {'skills': ['touch', 'juggle']}, "skills = ['touch', 'juggle']: must be a list of 1 to 1000 skills (touch, press,"),
        ('kroco_driver', {'seed': -1}, 'seed = -1: must be an integer of at least 0'),
        ('kroco_driver', {'scene': 'ballbx'}, "scene = 'ballbx': must be one of 'skills', 'ballbox'"),
        ('kroco_driver', {'start_delay_s': 1e300}, 'start_delay_s = 1e+300: must be a number from 0 to 3600'),
        ('kroco_driver', {'scene': 'ballbox', 'command_timeout_s': 0.0}, 'command_timeout_s = 0.0: must be a number from 0.001 to 10'),
        ('kroco_driver', {'scene': 'ballbox', 'ball_start': [0.0]}, 'ball_start = [0.0]: must be a list of 2 items, each a number from -1 to 1'),
        ('kroco_driver', {'environment_offset': [0.0, 0.3, 0.0]}, 'environment_offset = [0.0, 0.3, 0.0]: must be a list of 3 items, each a number from -0.2 to 0.2'),
        ('kroco_executor', {'max_force_n': 0.0}, 'max_force_n = 0.0: must be a number above 0'),
        ('kroco_executor', {'input_timeout_s': 0.0}, 'input_timeout_s = 0.0: must be a number from 0.001 to 10'),
        ('kroco_policy', {'tare': [1.0]}, 'tare = [1.0]: must be six numbers'),
        ('kroco_policy', {'input_timeout_s': -0.1}, 'input_timeout_s = -0.1: must be a number from 0.001 to 10'),
        ('kroco_classifier', {'model_path': 'x' * 5000}, "model_path = 'xxxxxxxxxxxxxxxxxxxx'... (5000 characters): must be a path of at most 4096 characters"),
    ],
)  # fmt: skip
def test_a_bad_value_is_named_with_what_is_allowed(node, values, says):
    assert f'parameter {says}' in _refused(node, **values)


def test_long_values_are_shortened_in_the_line():
    assert shown_value('x' * 1000) == "'xxxxxxxxxxxxxxxxxxxx'... (1000 characters)"
    assert shown_value([1.0] * 500) == '[1.0, 1.0, ...] (500 items)'
    assert shown_value((1.0, 2.0)) == '[1.0, 2.0]'
    text = str(ParameterError('skills', ['x' * 10**6] * 3, 'a list'))
    assert len(text) < 200, text  # not a million characters


@pytest.mark.parametrize('path', FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_the_shipped_files_pass(path):
    doc = read_param_file(path)
    for node in NODES:
        check_node(node, sections(doc, f'/{node}'))


def test_sections_apply_as_ros_applies_them():
    doc = {
        '/**': {'ros__parameters': {'frame_id': 'all'}},
        'kroco_segmenter': {'ros__parameters': {'gap_s': 0.5, 'x': {'y': 1}}},
        'left': {'kroco_segmenter': {'ros__parameters': {'gap_s': 0.75}}},
        '/left/*': {'ros__parameters': {'min_samples': 4}},
        'other': {'ros__parameters': {'gap_s': 9.0}},
    }
    assert sections(doc, '/kroco_segmenter') == {'frame_id': 'all', 'gap_s': 0.5, 'x.y': 1}
    assert sections(doc, '/left/kroco_segmenter') == {
        'frame_id': 'all',
        'gap_s': 0.75,
        'min_samples': 4,
    }


def test_a_file_that_is_no_parameter_file_is_one_line(tmp_path):
    cases = {
        'force_threshold: [1, 2\n': "is not YAML: expected ',' or ']', but got '<stream end>'",
        '- a\n- b\n': 'not a ROS parameter file',
        '\xff\xfe': 'not text',
    }
    for i, (content, says) in enumerate(cases.items()):
        path = tmp_path / f'{i}.yaml'
        path.write_bytes(content.encode('latin-1'))
        with pytest.raises(ParamFileError, match=re.escape(says)):
            read_param_file(path)
    with pytest.raises(ParamFileError, match='cannot be read'):
        read_param_file(tmp_path / 'missing.yaml')


def test_a_value_whose_type_ros_may_read_otherwise_is_left_to_the_node():
    """PyYAML reads `1e3` and `nan` as strings, ROS's parser as numbers: the node judges
    (`nan` it refuses, `1e3` it takes); `rate_hz: 250` ROS surely reads as an integer."""
    check_node('kroco_segmenter', {'force_threshold': '1e3', 'gap_s': 'nan'})
    assert 'must be a number with a decimal point' in _refused('kroco_driver', rate_hz=250)


@pytest.mark.parametrize(
    ('name', 'ok'),
    [
        ('wrench', True),
        ('/franka_robot_state_broadcaster/current_pose', True),
        ('ft_sensor/wrench', True),
        ('~/wrench', True),
        ('~', True),
        ('_private', True),
        ('', False),
        ('a//b', False),
        ('a/', False),
        ('1abc', False),
        ('a/1b', False),
        ('a b', False),
        ('~wrench', False),
        ('{node}/wrench', False),
        ('a' * 201, False),
    ],
)
def test_topic_names(name, ok):
    assert TopicName().accepts(name) is ok


def _yaml(v) -> str:
    """A default as a parameter file writes it."""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, list):
        return '[' + ', '.join(_yaml(x) for x in v) + ']'
    if isinstance(v, str):
        return v or "''"
    return repr(v)


def parameter_rows() -> list[str]:
    """The rows of docs/robustness.md's table 'What each parameter allows'."""
    rows = []
    for node, tables in _all_tables():
        scene = tables[-1][1](dict(tables[-1][0])) if node == 'kroco_driver' else None
        label = node + (
            f' ({"ballbox" if hasattr(scene, "ball_start") else "skills"})' if scene else ''
        )
        for table, _, allowed in tables:
            for name, default in table.items():
                if label.endswith('(ballbox)') and name == 'scene':
                    continue  # said once, in the skills rows
                shown = f'`{_yaml(default)}`'
                rows.append(f'| {label} | `{name}` | {shown} | {allowed[name]} |')
    return rows


def test_the_docs_list_what_each_parameter_allows():
    doc = (ROOT / 'docs' / 'robustness.md').read_text()
    start = doc.index('<!-- parameter ranges: begin -->')
    end = doc.index('<!-- parameter ranges: end -->')
    listed = [line for line in doc[start:end].splitlines() if line.startswith('| kroco_')]
    assert listed == parameter_rows(), '\n'.join(parameter_rows())
