"""The safe-start figures of a recorded run (made-up scans: the rules, each able to fail)."""
from __future__ import annotations

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.analysis.scan import Scan
from i2c_ros.evaluation.safe_start import main, start_figures


@pytest.fixture(scope='module')
def ur5() -> tasks.Task:
    return tasks.make('ur5_reach')


def _scan(task: tasks.Task, x0: np.ndarray, plan_at: int, commands: list[tuple[int, float]]
          ) -> Scan:
    states = np.stack([x0 + 0.001 * k for k in range(5)])
    stamps = np.arange(1, 6, dtype=np.int64) * 10**7
    u = np.array([np.full(task.nu, scale) * task.u_max for _, scale in commands])
    return Scan('made-up', task, state_log=stamps, state_stamp=stamps, states=states,
                command_log=np.array([stamps[i] + 1 for i, _ in commands], np.int64),
                command_stamp=np.array([stamps[i] for i, _ in commands], np.int64),
                commands=u, plan_stamp=[int(stamps[plan_at])])


def test_a_start_from_the_received_state_within_the_limits(ur5):
    x0 = ur5.x0.copy()
    x0[:6] += 0.3
    s = _scan(ur5, x0, 1, [(1, 0.5), (2, -1.0), (3, 0.2)])
    r = start_figures(s, s.states[1:2].copy())
    assert r['first_plan_from_state'] and r['first_plan_state_error'] == 0.0
    assert r['commands_before_first_plan'] == 0 and r['first_command_answers']
    assert r['max_command_over_limit'] == pytest.approx(1.0)
    assert r['distance_from_task_start_rad'] == pytest.approx(0.3)


def test_what_a_bad_start_shows(ur5):
    s = _scan(ur5, ur5.x0.copy(), 2, [(0, 0.1), (2, 1.5)])
    r = start_figures(s, ur5.x0[None, :] + 0.05)
    assert r['commands_before_first_plan'] == 1  # a command answered a state before the plan
    assert r['max_command_over_limit'] == pytest.approx(1.5)
    assert r['first_plan_state_error'] == pytest.approx(0.048)


def test_bad_input_is_one_line(tmp_path, capsys):
    assert main([str(tmp_path / 'none.mcap'), 'ur5_reach']) == 2
    err = capsys.readouterr().err
    assert err.startswith('safe_start: error:') and err.count('\n') == 1
    assert main([]) == 2
