"""Bad input gets a clear error, never a NaN result."""
import numpy as np
import pytest

from i2c_ros import I2C, tasks
from i2c_ros.solver.options import OPTIONS, OptionsError, SolverOptions


@pytest.mark.parametrize('name, value', [
    ('inference', 'magic'), ('mode', 'closed'), ('gate', 'hard'), ('schedule', 'fast'),
    ('execution_gate', 'wide'), ('covariance_control', True), ('gate_probability', 0.3),
    ('alpha', -1.0), ('alpha', float('inf')), ('alpha_max', float('nan')),
    ('alpha_damping', 1.5), ('input_prior_cov', -1.0), ('open_loop_iterations', 0),
    ('tempered_prior_scale', 0.5), ('alpha_adaptive', 1)])
def test_a_bad_option_is_refused_by_its_declaration(short_pendulum, name, value):
    """``I2C`` refuses what the option's declaration refuses, with the same one reason."""
    reason = OPTIONS[name].check(value)
    assert reason is not None and reason.startswith(f'{name} must be ')
    with pytest.raises(OptionsError) as err:
        I2C(short_pendulum, **{name: value})
    assert err.value.reasons == {name: reason} and str(err.value) == reason
    with pytest.raises(OptionsError) as err:
        I2C(short_pendulum, SolverOptions(), **{name: value})
    assert err.value.reasons == {name: reason}


@pytest.mark.parametrize('name', ['p', 'gating', 'horizon', 'input_prior_cov_matrix'])
def test_a_keyword_that_is_no_solver_option_is_refused(short_pendulum, name):
    with pytest.raises(OptionsError) as err:
        I2C(short_pendulum, **{name: 0.9})
    assert err.value.reasons == {name: f'unknown option {name!r}'}


def test_the_options_object_and_keywords_combine():
    task = tasks.pendulum(horizon=10)
    base = SolverOptions(mode='feedback', alpha=0.5)
    assert I2C(task).options == SolverOptions()
    assert I2C(task, base).options is base
    assert I2C(task, base, alpha=0.2, gate_probability=0.9).options == SolverOptions(
        mode='feedback', alpha=0.2, gate_probability=0.9)
    assert base.alpha == 0.5
    with pytest.raises(OptionsError, match='options must be a SolverOptions'):
        I2C(task, 'cubature')


def test_what_needs_the_task_is_checked_with_the_task(short_pendulum):
    with pytest.raises(ValueError, match="task 'pendulum' has no covariance target"):
        I2C(short_pendulum, covariance_control='exact')
    with pytest.raises(ValueError, match="task 'pendulum' has no compiled model"):
        I2C(short_pendulum.with_options(compiled=None), compiled=True)
    with pytest.raises(ValueError, match='input_prior_mean must broadcast'):
        I2C(short_pendulum, input_prior_mean=np.zeros((3, 2)))
    with pytest.raises(ValueError, match='input_prior_mean must be finite'):
        I2C(short_pendulum, input_prior_mean=np.nan)


def test_unknown_names_are_refused():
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
        I2C(task.with_options(input_prior_cov=-np.eye(2)))
    with pytest.raises(ValueError, match='positive definite'):
        I2C(task.with_options(x0_cov=np.diag([1.0, 0.0, 1.0])))
    with pytest.raises(ValueError, match='symmetric'):
        I2C(task.with_options(input_prior_cov=np.array([[1.0, 0.5], [0.0, 1.0]])))
    with pytest.raises(ValueError, match='x0 must be'):
        I2C(task).solve(x0=[np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match='iterations'):
        I2C(task).solve(iterations=0)
    with pytest.raises(ValueError, match='horizon'):
        I2C(task.with_options(horizon=0))


def test_results_are_finite(short_pendulum):
    sol = I2C(short_pendulum).solve(iterations=5)
    for a in (sol.joint_mean, sol.joint_cov, sol.policy.K, sol.policy.k, sol.policy.Sigma):
        assert np.all(np.isfinite(a))
