"""`kroco launch --execute PROGRAM` (cli/launch_execute.py): the commanded driver and
kroco-executor as separate processes. A press program runs to success on a lowered
table and the launch exits 0; a program whose approach finds nothing within the
executor's `search_m` fails, and the executor's one line says why (exit 1); a program
that does not load is one line and exit 2, before anything starts."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')

from kroco_ros.cli import main
from kroco_ros.cli.scene_change import placed
from kroco_ros.core.execution import Move, read_program, write_program
from support.processes import KROCO, Proc, own_lines, with_node_executables

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group('execute_launch')]  # one program

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope='module')
def press_yaml(tmp_path_factory) -> Path:
    """Entry 25's press (22.97 N) at the table's work point, from 1.5 cm, held 1 s."""
    tmp = tmp_path_factory.mktemp('programs')
    made = tmp / 'made.yaml'
    dataset = str(ROOT / 'src/kroco_ros/data/kroco_sim.h5')
    assert main(['instances', dataset, '--entry', '25', '--program', '-o', str(made)]) == 0
    program = placed(read_program(made), 'table', 'cylinder', seed=0)
    (press,) = program.skills
    n = np.asarray(press.contact_normal)
    start = Move(press.task_position + 0.015 * n, program.steps[0].orientation)
    path = tmp / 'press.yaml'
    write_program(path, replace(program, steps=[start, replace(press, hold_s=1.0)]))
    return path


def _launch(args, tmp_path) -> tuple[int, str]:
    shims = tmp_path / 'bin'
    shims.mkdir(exist_ok=True)
    p = Proc([KROCO, 'launch', *args], env=with_node_executables(shims))
    try:
        code = p.finish(timeout=120)
    finally:
        p.kill()
    return code, ''.join(p.lines)


def test_a_press_program_runs_to_success_on_a_lowered_table_and_exits_0(press_yaml, tmp_path):
    code, out = _launch(['--execute', str(press_yaml), '--move', '0', '0', '-0.01'], tmp_path)
    assert code == 0, out
    assert 'the scene moved (+0.0, +0.0, -1.0) cm' in out
    assert '[driver]   [INFO] the environment moved (+0.0, +0.0, -1.0) cm' in out, out
    (line,) = [x for x in out.splitlines() if 'step 2/2 press: done' in x]
    held = float(line.split(', force ')[1].split(' N')[0])
    assert abs(held - 22.97) < 0.1 * 22.97, line
    assert '[executor] [INFO] done' in out


def test_a_press_that_finds_nothing_fails_with_one_line_and_exit_1(press_yaml, tmp_path):
    params = tmp_path / 'short_search.yaml'
    params.write_text('kroco_executor:\n  ros__parameters:\n    search_m: 0.005\n')
    args = ['--execute', str(press_yaml), '--params-file', str(params)]
    code, out = _launch(args, tmp_path)
    assert code == 1, out
    (line,) = [x for x in out.splitlines() if 'kroco-executor: failed:' in x]
    assert line.endswith('step 2 (press): no contact within search_m 0.005 m'), line
    assert '[kroco] executor exited with 1; stopping the rest' in out


def test_a_program_that_does_not_load_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('program: 1\nsteps:\n- gripper: 2.0\n')
    code, out = _launch(['--execute', str(bad)], tmp_path)
    assert code == 2, out
    assert own_lines(out) == [
        f'kroco launch: error: {bad}: line 3: step 1: gripper must be within 0 (open) and '
        '1 (closed), got 2.0'
    ]
