"""The optimisation schedules (solver/schedule.py) and the induced expert gate (induced.py)."""
import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.evaluation.rollouts import rollout
from i2c_ros.solver.i2c import I2C
from i2c_ros.solver.induced import induced_states, step_probability
from i2c_ros.solver.policy import chi2_threshold
from i2c_ros.solver.schedule import model_cost


def test_step_probability_is_the_union_bound():
    assert step_probability(0.95, 100) == pytest.approx(1 - 0.05 / 100)
    assert step_probability(0.9, 1) == pytest.approx(0.9)
    with pytest.raises(ValueError):
        step_probability(1.0, 10)


def test_induced_states_are_exact_for_a_linear_closed_loop():
    rng = np.random.default_rng(1)
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.0], [0.1]])
    H = 12
    K = rng.normal(scale=0.5, size=(H, 1, 2))
    k = rng.normal(size=(H, 1))
    W = np.diag([1e-3, 2e-3])
    x0, S0 = np.array([1.0, -0.5]), np.diag([0.1, 0.05])
    m, S = induced_states(lambda x, u: x @ A.T + u @ B.T, lambda u: u, K, k, x0, S0, W)
    mx, C = x0.copy(), S0.copy()
    for t in range(H):
        np.testing.assert_allclose(m[t], mx, atol=1e-12)
        np.testing.assert_allclose(S[t], C, atol=1e-12)
        Acl = A + B @ K[t]
        mx = A @ mx + B @ (k[t] + K[t] @ mx)
        C = Acl @ C @ Acl.T + W


def test_the_policy_gates_on_the_region_it_carries():
    sol = I2C(tasks.pendulum(horizon=20), schedule='expert', execution_gate='posterior',
              gate_per_trajectory=False).solve(iterations=3)
    pol = sol.policy
    assert pol.gate_mean is None and pol.threshold == pytest.approx(chi2_threshold(0.95, 2))
    far = pol.mx[5] + 10.0 * np.sqrt(np.diag(pol.Sx[5]))
    assert not pol.inside(5, far)
    wide = pol.with_gate(pol.mx + 0.0, pol.Sx * 1e4, per_trajectory=True).gated(True, 0.95)
    assert wide.inside(5, far)
    assert wide.threshold == pytest.approx(chi2_threshold(1 - 0.05 / 20, 2))


def test_the_induced_gate_applies_the_feedback_where_the_plant_goes():
    task = tasks.pendulum(horizon=40)
    shares = {}
    for gate in ('posterior', 'induced'):
        sol = I2C(task, schedule='expert', execution_gate=gate).solve(iterations=40)
        shares[gate] = float(np.mean(rollout(task, sol.policy, n=30, seed=0).inside))
    assert shares['induced'] > 0.95 > shares['posterior']


def test_open_loop_first_is_ff_iterations_then_expert_from_them():
    task = tasks.cartpole(horizon=40)
    sol = I2C(task, schedule='open_loop_first', open_loop_iterations=3).solve(iterations=5)
    ff = I2C(task, mode='open_loop').solve(iterations=3)
    ref = I2C(task, schedule='expert').solve(iterations=2, warm_start=ff, shift=0)
    np.testing.assert_allclose(sol.joint_mean, ref.joint_mean, rtol=1e-12, atol=1e-12)
    assert sol.iterations == 5 and sol.extras['schedule']['open_loop_iterations'] == 3


def test_best_keeps_the_candidate_that_costs_least_on_the_model():
    task = tasks.cartpole(horizon=60)
    sol = I2C(task, schedule='best', open_loop_iterations=4).solve(iterations=8)
    info = sol.extras['schedule']
    costs = info['model_costs']
    assert set(costs) == {'expert', 'open_loop_first', 'tempered'}
    assert info['kept'] == min(costs, key=costs.get)
    assert model_cost(task, sol.policy, task.x0) == pytest.approx(costs[info['kept']])
    plain = I2C(task, schedule='expert').solve(iterations=8)
    assert model_cost(task, plain.policy, task.x0) == pytest.approx(costs['expert'])


def test_best_leaves_out_a_candidate_whose_estep_fails(monkeypatch):
    from i2c_ros.solver import schedule
    from i2c_ros.solver.constants import SolverError

    def broken(*args, **kwargs):
        raise SolverError('E-step failed at iteration 3: a covariance lost positive '
                          'definiteness')

    task = tasks.pendulum(horizon=20)
    monkeypatch.setattr(schedule, 'tempered', broken)
    sol = I2C(task, schedule='best', open_loop_iterations=2).solve(iterations=4)
    info = sol.extras['schedule']
    assert set(info['model_costs']) == {'expert', 'open_loop_first'}
    assert info['failed'] == {'tempered': 'E-step failed at iteration 3: a covariance lost '
                                          'positive definiteness'}
    monkeypatch.setattr(schedule, 'open_loop_first', broken)
    monkeypatch.setattr(schedule, 'variant', lambda solver, mode: type(
        'Broken', (), {'solve': staticmethod(broken)})())
    with pytest.raises(SolverError, match='iteration 3'):
        I2C(task, schedule='best').solve(iterations=4)


def test_schedules_apply_only_to_cold_expert_solves():
    task = tasks.pendulum(horizon=20)
    ff = I2C(task, mode='open_loop', schedule='best').solve(iterations=4)
    assert 'schedule' not in ff.extras
    warm = I2C(task, schedule='best').solve(iterations=2, warm_start=ff, shift=1)
    assert 'schedule' not in warm.extras


def test_bad_schedule_options_are_refused():
    task = tasks.pendulum(horizon=10)
    for kw in ({'schedule': 'fast'}, {'execution_gate': 'wide'},
               {'open_loop_iterations': 0}, {'tempered_prior_scale': 0.5}):
        with pytest.raises(ValueError):
            I2C(task, **kw)


@pytest.mark.parametrize('name', ['pendulum', 'cartpole'])
def test_compiled_induced_states_equal_the_numpy_propagation(name):
    """The planner's compiled propagation of the gate equals the numpy reference."""
    task = tasks.make(name, horizon=60)
    solver = I2C(task, schedule='expert')
    policy = solver.solve(iterations=5).policy
    m1, S1 = induced_states(task.dynamics, task.clip, policy.K, policy.k, task.x0,
                            task.x0_cov, task.process_noise)
    m2, S2 = solver._induced(policy, task.x0, task.x0_cov)
    np.testing.assert_allclose(m2, m1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(S2, S1, rtol=1e-10, atol=1e-18)
    assert np.all(np.linalg.eigvalsh(S2[1:]) > 0)
