"""The goal rules of i2c_ros.tasks.outcome: the wrap convention, the upright threshold, the
hold, held through the end, and the reach of a Cartesian target."""
import math

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.tasks import outcome


@pytest.fixture(scope='module')
def pendulum():
    return tasks.make('pendulum')


def test_wrap_gives_plus_pi_at_both_ends():
    assert outcome.wrap_angle(math.pi) == math.pi
    assert outcome.wrap_angle(-math.pi) == math.pi
    assert outcome.wrap_angle(3 * math.pi) == math.pi
    assert outcome.wrap_angle(2 * math.pi - 0.1) == pytest.approx(-0.1)
    assert outcome.wrap_angle(-2 * math.pi + 0.1) == pytest.approx(0.1)
    assert outcome.wrap_angle(0.0) == 0.0
    assert isinstance(outcome.wrap_angle(1.0), float)
    wrapped = outcome.wrap_angle(np.array([[-math.pi, math.pi], [7.0, -7.0]]))
    assert wrapped.shape == (2, 2)
    np.testing.assert_allclose(wrapped, [[math.pi, math.pi], [7.0 - 2 * math.pi,
                                                              2 * math.pi - 7.0]])
    assert np.all((wrapped > -math.pi) & (wrapped <= math.pi))


def test_upright_threshold_is_strict_and_wraps(pendulum):
    t = outcome.UPRIGHT_THRESHOLD
    assert outcome.upright(pendulum, np.array([t - 1e-9, 0.0]))
    assert outcome.upright(pendulum, np.array([-(t - 1e-9), 5.0]))
    assert not outcome.upright(pendulum, np.array([t, 0.0]))
    assert not outcome.upright(pendulum, np.array([-t, 0.0]))
    assert outcome.upright(pendulum, np.array([4 * math.pi + 0.1, 0.0]))
    assert not outcome.upright(pendulum, np.array([math.pi, 0.0]))
    states = np.array([[0.1, 0.0], [0.3, 0.0], [2 * math.pi - 0.1, 0.0]])
    assert outcome.upright_states(pendulum, states).tolist() == [True, False, True]
    np.testing.assert_allclose(outcome.angle_from_upright(pendulum, states), [0.1, 0.3, 0.1])


def test_a_task_without_an_upright_coordinate_is_refused():
    lq = tasks.make('linear_covariance')
    assert lq.upright_index is None
    with pytest.raises(ValueError, match='upright'):
        outcome.upright(lq, np.zeros(lq.nx))


def test_time_to_upright_needs_the_hold_or_the_end():
    t = np.arange(100) * 0.05
    short_then_long = ((1.0 <= t) & (t < 1.5)) | ((3.0 <= t) & (t < 4.2))
    assert outcome.first_held(t, short_then_long) == pytest.approx(3.0)
    to_the_end = t >= 4.8  # 0.15 s, but it lasts to the end of the series
    assert outcome.first_held(t, to_the_end) == pytest.approx(4.8)
    gone_before_the_end = (2.0 <= t) & (t < 2.5)
    assert outcome.first_held(t, gone_before_the_end) is None
    assert outcome.first_held(t, np.zeros(100, bool)) is None
    exactly = np.array([0.0, 0.5, 1.0, 1.5])
    assert outcome.first_held(exactly, [True, True, True, False]) == 0.0  # 1.0 s is enough
    assert outcome.first_held(exactly, [True, True, False, False]) is None


def test_streaming_hold_gives_the_series_answer():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.01, 0.2, 300))
    ok = rng.uniform(size=300) < 0.9
    held = outcome.FirstHeld()
    for ti, oi in zip(t, ok, strict=True):
        held.add(float(ti), bool(oi))
    assert held.time == outcome.first_held(t, ok)
    assert held.time is not None


def test_held_to_end_needs_the_whole_last_second_and_a_second_of_series():
    t = np.arange(41) * 0.05  # 2 s
    ok = np.ones(41, bool)
    assert outcome.held_to_end(t, ok)
    ok[20] = False  # t = 1.0 s, exactly one second before the end: inside the window
    assert not outcome.held_to_end(t, ok)
    ok[20], ok[19] = True, False  # t = 0.95 s: before the window
    assert outcome.held_to_end(t, ok)
    assert outcome.last_second(t).sum() == 21
    assert not outcome.held_to_end(t[:10], np.ones(10, bool))  # 0.45 s of series
    assert not outcome.held_to_end(np.zeros(0), np.zeros(0, bool))


def test_settled_from_is_the_start_of_the_last_run():
    t = np.arange(6) * 0.5
    assert outcome.settled_from(t, np.array([False, True, False, True, True, True])) == 1.5
    assert outcome.settled_from(t, np.ones(6, bool)) == 0.0
    assert outcome.settled_from(t, np.array([True] * 5 + [False])) is None


def test_upright_angles_are_whole_turns():
    assert outcome.upright_angles(-0.1, 0.1) == [0.0]
    assert outcome.upright_angles(0.1, 6.0) == []
    assert outcome.upright_angles(-7.0, 13.0) == pytest.approx(
        [-2 * math.pi, 0.0, 2 * math.pi, 4 * math.pi])


def _held(task, segments, rate=50):
    """Joint-space states held at each ``(q, seconds)``, zero velocity, at ``rate`` Hz."""
    n = task.nx // 2
    rows = [np.concatenate([q, np.zeros(n)]) for q, s in segments
            for _ in range(int(round(s * rate)))]
    return np.arange(len(rows)) / rate, np.array(rows)


def test_every_joint_upright_is_stricter_than_the_upright_coordinate():
    pytest.importorskip('pinocchio')
    task = tasks.make('double_pendulum', horizon=10)
    states = np.array([[0.1, 2 * math.pi - 0.1, 0.0, 0.0], [0.1, 0.5, 0.0, 0.0]])
    assert outcome.upright_states(task, states).tolist() == [True, True]
    assert outcome.joints_upright(task, states).tolist() == [True, False]
    np.testing.assert_allclose(outcome.joint_angles_from_upright(task, states),
                               [[0.1, 0.1], [0.1, 0.5]])


def test_reach_of_a_target_held_and_left():
    pytest.importorskip('pinocchio')
    ur5 = tasks.make('ur5_reach', horizon=10)
    assert outcome.reach(tasks.make('pendulum'), np.zeros(1), np.zeros((1, 2))) is None
    goal, start = ur5.z_target[:6], ur5.x0[:6]
    t, states = _held(ur5, [(start, 0.5), (goal, 1.5)])
    r = outcome.reach(ur5, t + 10.0, states)  # any time origin
    assert r is not None and r.reached and r.final_error_m < 1e-3
    assert r.time_to_target_s == pytest.approx(0.5, abs=1e-9)
    assert outcome.position_error(ur5, states[:1])[0] > 0.2
    t, states = _held(ur5, [(goal, 1.5), (goal + 0.05, 0.2), (goal, 0.5)])
    r = outcome.reach(ur5, t, states)
    assert r is not None and not r.reached
    assert r.max_error_last_s_m > outcome.REACH_TOLERANCE_M
    assert r.time_to_target_s == pytest.approx(1.7, abs=1e-9)
    loose = outcome.reach(ur5, t, states, tolerance=1.0)
    assert loose is not None and loose.reached and loose.time_to_target_s == 0.0


def test_joint_limit_violations_count_states_past_a_limit_strictly():
    lower, upper = np.array([-1.0, -np.inf]), np.array([1.0, np.inf])
    q = np.array([[0.0, 0.0], [1.0, -50.0], [1.01, 0.0], [-1.5, 90.0], [1.2, -1e9]])
    assert outcome.joint_limit_violations(q, lower, upper) == 3
    assert outcome.joint_limit_violations(q[:2], lower, upper) == 0
    with pytest.raises(ValueError, match='positions must be'):
        outcome.joint_limit_violations(q[:, :1], lower, upper)
