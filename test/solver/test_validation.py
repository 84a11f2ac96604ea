"""Bad input gets a clear error, never a NaN result."""
import numpy as np
import pytest

from i2c_ros import I2C, tasks


def test_unknown_names_are_refused(short_pendulum):
    with pytest.raises(ValueError, match='unknown inference'):
        I2C(short_pendulum, inference='magic')
    with pytest.raises(ValueError, match='unknown mode'):
        I2C(short_pendulum, mode='closed')
    with pytest.raises(ValueError, match='unknown gate'):
        I2C(short_pendulum, gate='hard')
    with pytest.raises(ValueError, match='unknown task'):
        tasks.make('acrobot')


def test_bad_shapes_and_covariances_are_refused(lq_system):
    A, B, Q, R, Qf = lq_system
    with pytest.raises(ValueError, match='B must have shape'):
        tasks.linear_quadratic(A, B[:2], Q, R, Qf, horizon=5, x0=np.zeros(3))
    with pytest.raises(ValueError, match='x0 must have 3 entries'):
        tasks.linear_quadratic(A, B, Q, R, Qf, horizon=5, x0=np.zeros(2))
    with pytest.raises(ValueError, match='horizon'):
        tasks.linear_quadratic(A, B, Q, R, Qf, horizon=0, x0=np.zeros(3))
    task = tasks.linear_quadratic(A, B, Q, R, Qf, horizon=5, x0=np.zeros(3))
    with pytest.raises(ValueError, match='positive definite'):
        I2C(task, input_prior_cov=-1.0)
    with pytest.raises(ValueError, match='positive definite'):
        I2C(task.with_options(x0_cov=np.diag([1.0, 0.0, 1.0])))
    with pytest.raises(ValueError, match='symmetric'):
        I2C(task, input_prior_cov=np.array([[1.0, 0.5], [0.0, 1.0]]))
    with pytest.raises(ValueError, match='x0 must be'):
        I2C(task).solve(x0=[np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match='iterations'):
        I2C(task).solve(iterations=0)
    with pytest.raises(ValueError, match='alpha'):
        I2C(task, alpha=-1.0)
    with pytest.raises(ValueError, match='horizon'):
        I2C(task.with_options(horizon=0))


def test_results_are_finite(short_pendulum):
    sol = I2C(short_pendulum).solve(iterations=5)
    for a in (sol.joint_mean, sol.joint_cov, sol.policy.K, sol.policy.k, sol.policy.Sigma):
        assert np.all(np.isfinite(a))
