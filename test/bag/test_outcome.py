"""Reach and upright outcomes of a recorded run (i2c_ros.analysis.outcome), without ROS."""
import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.analysis import outcome

pytest.importorskip('pinocchio')


@pytest.fixture(scope='module')
def ur5():
    return tasks.make('ur5_reach', horizon=10)


def _run(task, segments):
    """States held at each ``(q, seconds)`` of ``segments``, 50 Hz, zero velocity."""
    n = task.nx // 2
    rows, t = [], []
    for q, seconds in segments:
        for _ in range(int(round(seconds * 50))):
            rows.append(np.concatenate([q, np.zeros(n)]))
            t.append(len(t) * 0.02)
    return np.array(t), np.array(rows)


def test_a_run_that_settles_on_the_target_has_reached_it(ur5):
    goal = ur5.z_target[:6]
    t, states = _run(ur5, [(ur5.x0[:6], 0.5), (goal, 1.5)])
    result = outcome.reach(ur5, t, states)
    assert result['reached'] is True
    assert result['final_position_error_m'] < 1e-3
    assert result['time_to_target_s'] == pytest.approx(0.5, abs=1e-9)
    start_error = np.linalg.norm(ur5.phi(states[:1])[0, 12:15] - ur5.z_target[12:15])
    assert start_error > 0.2


def test_leaving_the_target_in_the_last_second_is_not_reached(ur5):
    goal = ur5.z_target[:6]
    t, states = _run(ur5, [(goal, 1.5), (goal + 0.05, 0.2), (goal, 0.5)])
    result = outcome.reach(ur5, t, states)
    assert result['reached'] is False
    assert result['max_position_error_last_s_m'] > outcome.REACH_TOLERANCE_M
    assert result['time_to_target_s'] == pytest.approx(1.7, abs=1e-9)


def test_tasks_without_a_target_or_upright_give_nothing():
    pendulum = tasks.make('pendulum')
    t = np.arange(100) * pendulum.dt
    states = np.zeros((100, 2))
    assert outcome.reach(pendulum, t, states) == {}
    assert outcome.upright(pendulum, t, states) == {'upright': True}
    states[-5:, 0] = np.pi
    assert outcome.upright(pendulum, t, states) == {'upright': False}
