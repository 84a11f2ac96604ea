"""The URDF tasks' joint-limit features: layout, both model paths, tightening, bad inputs."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('pinocchio')
pytest.importorskip('example_robot_data')

from i2c_ros import tasks  # noqa: E402
from i2c_ros.planner.weights import apply_weights  # noqa: E402
from i2c_ros.solver.i2c import I2C  # noqa: E402
from i2c_ros.tasks.robots import joint_limits as jl  # noqa: E402
from i2c_ros.tasks.robots.shipped import UR5_SHOULDER_LIFT_LOWER  # noqa: E402
from i2c_ros.tasks.validation import TaskError  # noqa: E402

N = 6  # the UR5's joints


@pytest.fixture(scope='module')
def ur5() -> tasks.Task:
    return tasks.make('ur5_reach', {'joint_limits': True})


def _states(task: tasks.Task) -> np.ndarray:
    """The start, a shoulder past its limits, an elbow and a wrist past theirs."""
    x = np.tile(task.x0, (4, 1))
    lo, up = task.joint_limits.lower, task.joint_limits.upper
    x[1, 1] = lo[1] - 0.3
    x[2, 2] = up[2] + 0.2
    x[2, N + 2] = -task.joint_limits.velocity[2] - 0.5
    x[3, N + 4] = task.joint_limits.velocity[4] + 1.5
    return x


def test_limit_features_are_last_with_target_zero_and_their_weight(ur5: tasks.Task) -> None:
    plain = tasks.make('ur5_reach', {'joint_limits': False})
    assert ur5.nphi == plain.nphi + 2 * N and ur5.constraint_features == 2 * N
    assert plain.constraint_features == 0 and plain.joint_limits is None
    assert ur5.joint_limits.index == plain.nphi
    assert np.all(ur5.z_target[plain.nphi:ur5.nphi] == 0.0)
    assert np.all(ur5.zT_target[plain.nphi:] == 0.0)
    assert np.diag(ur5.Q)[plain.nphi:] == pytest.approx(np.full(2 * N, jl.LIMIT_WEIGHT))
    assert ur5.Q[:plain.nphi, :plain.nphi] == pytest.approx(plain.Q)
    assert ur5.phi(ur5.x0[None])[0, :plain.nphi] == pytest.approx(plain.phi(plain.x0[None])[0])


def test_features_are_the_signed_violations_on_both_model_paths(ur5: tasks.Task) -> None:
    plain = tasks.make('ur5_reach', {'compiled': False, 'joint_limits': True})
    x = _states(ur5)
    c = ur5.phi(x)[:, -2 * N:]
    assert c == pytest.approx(plain.phi(x)[:, -2 * N:], abs=1e-12)
    assert np.all(c[0] == 0.0)
    assert c[1, 1] == pytest.approx(-0.3) and c[2, 2] == pytest.approx(0.2)
    assert c[2, N + 2] == pytest.approx(-0.5) and c[3, N + 4] == pytest.approx(1.5)
    assert np.count_nonzero(c) == 4


def test_the_compiled_jacobian_of_the_limit_features_is_exact(ur5: tasks.Task) -> None:
    model = ur5.compiled
    assert model is not None
    x = np.ascontiguousarray(_states(ur5)[2])
    y, J = np.empty(ur5.nphi), np.empty((ur5.nphi, ur5.nx))
    model.features_jacobian(model.params, x, y, J)
    expected = jl.jacobian(x, ur5.joint_limits.bounds())
    assert J[-2 * N:] == pytest.approx(expected)


def test_tightened_moves_the_bounds_without_a_new_library(ur5: tasks.Task) -> None:
    position, velocity = np.full(N, 0.1), np.full(N, 0.5)
    tight = jl.tightened(ur5, position, velocity)
    assert tight.compiled is not None and ur5.compiled is not None
    assert tight.compiled.features is ur5.compiled.features
    x = np.tile(ur5.x0, (1, 1))
    x[0, 2] = ur5.joint_limits.upper[2] - 0.05
    x[0, N] = ur5.joint_limits.velocity[0] - 0.2
    assert np.all(ur5.phi(x)[0, -2 * N:] == 0.0)
    c = tight.phi(x)[0, -2 * N:]
    assert c[2] == pytest.approx(0.05) and c[N] == pytest.approx(0.3)
    assert tight.joint_limits.chance_position == pytest.approx(position)


def test_the_m_step_does_not_count_the_limit_features(ur5: tasks.Task) -> None:
    plain = tasks.make('ur5_reach', {'joint_limits': False})
    assert I2C(ur5).alpha_rule().n_obs == I2C(plain).alpha_rule().n_obs


def test_live_weights_keep_the_limit_block(ur5: tasks.Task) -> None:
    heavier = apply_weights(ur5, position_weight=2e4)
    assert heavier.Q.shape == ur5.Q.shape
    assert np.diag(heavier.Q)[-2 * N:] == pytest.approx(np.full(2 * N, jl.LIMIT_WEIGHT))
    assert np.diag(heavier.Q)[2 * N:2 * N + 3] == pytest.approx(np.full(3, 2e4))


@pytest.mark.parametrize('args,words', [
    ({'position_limits': {'elbow_joint': [1.0, 0.5]}}, 'lower 1 > upper 0.5'),
    ({'limit_margin': -0.01}, 'limit_margin must be finite and >= 0'),
    ({'limit_confidence': 1.5}, 'limit_confidence must lie in (0, 1)'),
    ({'limit_confidence': 0.0}, 'limit_confidence must lie in (0, 1)'),
    ({'position_limits': {'shoulder_lift_joint': [-1.0, 0.0]}},
     'start position -1.2 of shoulder_lift_joint violates'),
    ({'limit_margin': 3.2}, 'limit_margin 3.2 closes the limits of elbow_joint')])
def test_bad_limit_inputs_are_refused_in_one_line(args: dict[str, object], words: str) -> None:
    with pytest.raises(TaskError) as error:
        tasks.make('ur5_reach', {'joint_limits': True, **args})
    assert words in str(error.value) and '\n' not in str(error.value)


def test_without_joint_limits_the_options_are_not_checked() -> None:
    task = tasks.make('ur5_reach', {'joint_limits': False, 'limit_margin': 0.05})
    assert task.joint_limits is None


def test_the_limited_reach_targets_a_posture_within_its_tightened_limit() -> None:
    task = tasks.make('ur5_reach_limited')
    limits = task.joint_limits
    assert limits.lower[1] == UR5_SHOULDER_LIFT_LOWER and limits.confidence == 0.95
    assert task.position_limits[1] == pytest.approx((UR5_SHOULDER_LIFT_LOWER, 2 * np.pi))
    assert task.z_target[1] >= UR5_SHOULDER_LIFT_LOWER
