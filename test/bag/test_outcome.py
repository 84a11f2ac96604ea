"""The goal figures of a recorded run (i2c_ros.analysis.outcome), as the demo reports them."""
import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.analysis import outcome
from i2c_ros.tasks.outcome import REACH_TOLERANCE_M


def _run(task, segments):
    """States held at each ``(q, seconds)`` of ``segments``, 50 Hz, zero velocity."""
    n = task.nx // 2
    rows, t = [], []
    for q, seconds in segments:
        for _ in range(int(round(seconds * 50))):
            rows.append(np.concatenate([q, np.zeros(n)]))
            t.append(len(t) * 0.02)
    return np.array(t), np.array(rows)


def test_a_reach_task_reports_the_target_figures():
    pytest.importorskip('pinocchio')
    ur5 = tasks.make('ur5_reach', horizon=10)
    goal = ur5.z_target[:6]
    t, states = _run(ur5, [(goal, 1.5), (goal + 0.05, 0.2), (goal, 0.5)])
    figures = outcome.goal_figures(ur5, t, states)
    assert list(figures) == ['reached', 'final_position_error_m',
                             'max_position_error_last_s_m', 'time_to_target_s']
    assert figures['reached'] is False
    assert figures['final_position_error_m'] < 1e-3
    assert figures['max_position_error_last_s_m'] > REACH_TOLERANCE_M
    assert figures['time_to_target_s'] == pytest.approx(1.7, abs=1e-9)


def test_a_swing_up_reports_upright_through_the_last_second_only():
    pendulum = tasks.make('pendulum')
    t = np.arange(100) * pendulum.dt
    states = np.zeros((100, 2))
    assert outcome.goal_figures(pendulum, t, states) == {'upright': True}
    states[-5:, 0] = np.pi
    assert outcome.goal_figures(pendulum, t, states) == {'upright': False}
    states[-5:, 0] = 0.0
    states[:5, 0] = np.pi  # long before the last second
    assert outcome.goal_figures(pendulum, t, states) == {'upright': True}
    assert outcome.goal_figures(pendulum, t[:0], states[:0]) == {}
    lq = tasks.make('linear_covariance')
    assert outcome.goal_figures(lq, t, np.zeros((100, lq.nx))) == {}
