"""The compiled fast path and the plain numpy path agree (to 1e-9)."""
import numpy as np
import pytest

from i2c_ros import I2C, tasks


@pytest.mark.parametrize('name', ['pendulum', 'cartpole', 'linear_covariance'])
@pytest.mark.parametrize('mode', ['open_loop', 'feedback', 'expert'])
def test_fast_and_plain_paths_agree(name, mode):
    task = tasks.make(name, horizon=20)
    covariance = name == 'linear_covariance'
    kwargs = dict(inference='cubature', mode=mode,
                  covariance_control='anneal' if covariance else 'off',
                  alpha_adaptive=not covariance)
    fast = I2C(task, compiled=True, **kwargs).solve(iterations=4)
    plain = I2C(task, compiled=False, **kwargs).solve(iterations=4)
    for a, b in [(fast.joint_mean, plain.joint_mean), (fast.joint_cov, plain.joint_cov),
                 (fast.policy.K, plain.policy.K), (fast.policy.k, plain.policy.k)]:
        scale = max(1.0, np.abs(b).max())
        assert np.abs(a - b).max() <= 1e-9 * scale
    assert fast.alpha == pytest.approx(plain.alpha, rel=1e-9)


def test_user_task_in_plain_numpy_runs_on_the_plain_path():
    base = tasks.pendulum(horizon=15)

    def dynamics(x, u):
        return base.dynamics(x, u)

    user = base.with_options(dynamics=dynamics, compiled=None)
    sol = I2C(user).solve(iterations=3)
    ref = I2C(base, compiled=True).solve(iterations=3)
    np.testing.assert_allclose(sol.joint_mean, ref.joint_mean, rtol=1e-9, atol=1e-12)
