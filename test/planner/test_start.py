"""Start outputs: the LQR hold keeps the arm where it is; the gravity output is rnea's."""
from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip('pinocchio')
pytest.importorskip('example_robot_data')

from i2c_ros import tasks  # noqa: E402
from i2c_ros.planner.start import StartError, gravity_output, hold_output  # noqa: E402
from i2c_ros.tasks.robots import load_robot, ur5_reach  # noqa: E402


@pytest.fixture(scope='module')
def ur5() -> tasks.Task:
    return ur5_reach()


def _run(task: tasks.Task, x: np.ndarray, command, seconds: float) -> np.ndarray:
    xs = [x]
    for _ in range(int(round(seconds / task.dt))):
        xs.append(task.dynamics(xs[-1][None], command(xs[-1])[None])[0])
    return np.array(xs)


def test_the_hold_keeps_the_arm_near_its_position_for_a_second(ur5: tasks.Task) -> None:
    q = np.asarray(ur5.x0[:6]) + 0.3
    x = np.concatenate([q, 0.2 * np.ones(6)])  # moving at the first state
    hold = hold_output(ur5, x)
    held = _run(ur5, x, lambda s: hold.act(0, s).u, 1.0)
    assert np.abs(held[:, :6] - q).max() < 0.02
    assert np.abs(held[-1, 6:]).max() < 0.05
    zero = _run(ur5, x, lambda s: np.zeros(6), 1.0)
    assert np.abs(zero[:, :6] - q).max() > 0.2  # without it the arm falls
    assert np.all(np.abs(hold.act(0, x).u) <= ur5.u_max)


def test_the_gravity_output_is_rnea_at_zero_velocity_and_acceleration(ur5: tasks.Task) -> None:
    robot = load_robot('ur5')
    q = np.array([0.4, -0.8, 0.9, -1.2, 0.3, 0.1])
    rnea = pin.rnea(robot.model, robot.model.createData(), q, np.zeros(6), np.zeros(6))
    out = gravity_output(ur5, np.concatenate([q, np.full(6, 5.0)]))
    np.testing.assert_allclose(out, np.clip(rnea, ur5.u_min, ur5.u_max), atol=1e-12)
    weak = ur5_reach(u_max=5.0)
    np.testing.assert_allclose(gravity_output(weak, np.concatenate([q, np.zeros(6)])),
                               np.clip(rnea, -5.0, 5.0), atol=1e-12)
    assert np.abs(rnea).max() > 5.0


def test_the_hold_of_a_task_without_a_robot_is_the_lqr_about_its_equilibrium() -> None:
    cartpole = tasks.cartpole()
    hold = hold_output(cartpole, np.array([0.2, np.pi, 0.3, 0.0]))
    held = _run(cartpole, np.array([0.2, np.pi, 0.3, 0.0]), lambda s: hold.act(0, s).u, 2.0)
    assert abs(held[-1, 0] - 0.2) < 0.02 and abs(held[-1, 2]) < 0.05


def test_start_outputs_a_task_cannot_give_are_one_line() -> None:
    with pytest.raises(StartError, match='no robot model'):
        gravity_output(tasks.pendulum(), np.zeros(2))
    with pytest.raises(StartError, match='12 finite numbers'):
        hold_output(ur5_reach(), np.full(12, np.nan))
    with pytest.raises(StartError, match='tolerances must be positive'):
        hold_output(tasks.pendulum(), np.zeros(2), position_tolerance=0.0)
