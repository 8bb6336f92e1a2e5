"""Executing a taught program in the simulator (sim/teaching/execute.py) on a scene moved
from where it was taught: a press finds the block's top where it now is and holds its
force within 10 %, where replaying the taught poses presses air or crushes; a touch
stops within 1 N of its threshold."""

from __future__ import annotations

import numpy as np
import pytest

from kroco_ros.core.execution.program import dumps, loads
from kroco_ros.sim.teaching.execute import SceneChange, replay, run_program, teach


@pytest.fixture(scope='module')
def taught_press():
    return teach('press', 'block', seed=1)


@pytest.mark.parametrize(
    'change',
    [
        SceneChange((-0.02, 0.02, -0.04), yaw_deg=-15.0, stiffness=30000.0),
    ],
    ids=['down-soft'],
)
def test_a_press_on_a_moved_block_reaches_and_holds_its_force(taught_press, change):
    inst, samples, program = taught_press
    assert not inst.unknown and inst.force > 2.0
    program = loads(dumps(program))  # what `kroco execute` reads
    run = run_program(program, 'block', 'gripper', change, seed=1)
    runner = run.runner
    assert runner.outcome == 'done', runner.reason
    (press,) = [r.controller for r in runner.results if r.kind == 'press']
    held = press.phase_forces('skill', settle_s=0.2)
    assert len(held) > 0.8 * (inst.hold_s - 0.2) * 250
    assert np.all(np.abs(held - inst.force) <= 0.1 * inst.force), (held.min(), held.max())
    top = 0.0 + change.offset[2]  # the block's top moved with it, relative to the taught
    assert press.contact_p[2] - inst.task_position[2] == pytest.approx(top, abs=0.004)
    # The baseline: the taught poses replayed in position control.
    base = replay(samples, 'block', 'gripper', change, seed=1)
    f = base.force @ inst.contact_normal
    reached = np.abs(f - inst.force) <= 0.1 * inst.force
    assert reached.sum() < 0.5 * len(held), 'the replay should not hold the press'


def test_a_touch_on_a_lowered_block_stops_within_1_n_of_its_threshold():
    inst, _, program = teach('touch', 'block', seed=3)
    assert np.isfinite(inst.threshold) and inst.motion_direction.any()
    run = run_program(program, 'block', 'gripper', SceneChange((0.01, 0.03, -0.03), 8.0), seed=3)
    assert run.runner.outcome == 'done', run.runner.reason
    (touch,) = [r.controller for r in run.runner.results if r.kind == 'touch']
    peak = max(touch.phase_forces('approach').max(), touch.phase_forces('retreat').max())
    assert abs(peak - inst.threshold) < 1.0, (peak, inst.threshold)


def test_kroco_execute_runs_a_program_file_on_a_moved_scene(taught_press, tmp_path, capsys):
    from kroco_ros.cli import main
    from kroco_ros.core.execution import write_program

    path = tmp_path / 'press.yaml'
    write_program(path, taught_press[2])
    rc = main(
        ['execute', str(path), '--move', '0.02', '-0.01', '0.035', '--yaw', '10', '--seed', '1']
    )
    out = capsys.readouterr().out
    assert rc == 0, out
    assert 'press: done' in out and out.strip().endswith('done')
    bad = path.read_text().replace('skill: press', 'skill: squeeze')
    (tmp_path / 'bad.yaml').write_text(bad)
    assert main(['execute', str(tmp_path / 'bad.yaml')]) == 2
    line = next(k + 1 for k, t in enumerate(bad.splitlines()) if t.startswith('- skill'))
    assert f"line {line}: step 4: skill: unknown skill 'squeeze'" in capsys.readouterr().err
