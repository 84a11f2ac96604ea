"""M-step for alpha, its damping and freeze (method section 5).

``alpha_new = (nz H + nzT) / expected cost``, damped by clipping the ratio of ``1/alpha``
(old over new) to ``[c, 2 - c]``: ``c = 0`` lets alpha grow freely but at most halve,
``c = 1`` freezes it.
"""
import numpy as np
import pytest

from i2c_ros import I2C, tasks
from i2c_ros.solver.mstep import alpha_update


def test_alpha_update_clips_the_inverse_ratio():
    assert alpha_update(1.0, 10.0, 10, 0.0) == pytest.approx(1.0)
    assert alpha_update(1.0, 1.0, 10, 0.0) == pytest.approx(10.0)
    assert alpha_update(1.0, 100.0, 10, 0.0) == pytest.approx(0.5)
    assert alpha_update(1.0, 100.0, 10, 0.9) == pytest.approx(1 / 1.1)
    assert alpha_update(1.0, 1.0, 10, 0.9) == pytest.approx(1 / 0.9)
    assert alpha_update(2.0, 1.0, 10, 1.0) == 2.0


N_OBS = 4 * 30 + 3
"""``nz H + nzT`` of the 30-step pendulum: ``g = [sin, cos, thd, u]``, ``phi_T`` of size 3."""


@pytest.mark.parametrize('alpha, expected, c, new', [
    (0.01, 2015.0, 0.0, 0.2),             # ratio 0.05, free: 403 / 2015
    (0.002, 2015.0, 0.0, 0.2),            # unclipped, the old alpha does not matter
    (0.1, 2015.0, 0.0, 0.2),              # ratio 0.5, still free
    (0.3, 2015.0, 0.0, 0.2),              # ratio 1.5 < 2: free
    (1.0, 2015.0, 0.0, 0.5),              # ratio 5 clipped to 2: at most halve
    (0.01, 2015.0, 0.5, 0.02),            # ratio 0.05 clipped to c = 0.5: doubles
    (0.01, 403.0 * 95, 0.95, 0.01 / 0.95),  # ratio exactly c: also n_obs / expected
    (0.01, 403.0 * 200, 0.95, 0.01 / 1.05),  # ratio 2 clipped to 2 - c
    (0.01, 2015.0, 1.0, 0.01),            # c = 1 freezes
    (0.01, 1e300, 1.0, 0.01),
    (0.01, float('inf'), 0.0, 0.01),      # no finite expected cost: keep alpha
    (0.01, float('nan'), 0.0, 0.01),
    (0.01, 0.0, 0.0, 0.01),
])
def test_alpha_update_exact_values(alpha, expected, c, new):
    """Method section 5 with ``n_obs = 403`` (the pendulum's ``4 * 100 + 3``)."""
    assert alpha_update(alpha, expected, 403, c) == pytest.approx(new, rel=1e-14)


@pytest.mark.parametrize('compiled', [True, False])
@pytest.mark.parametrize('alpha0, c, first', [
    (0.01, 0.0, 'free'), (1e-4, 0.0, 'free'), (1e-4, 0.5, 'low'), (1e-4, 0.95, 'low'),
    (1.0, 0.0, 'high'), (1.0, 0.5, 'high'), (100.0, 0.95, 'high'),
])
def test_solver_alpha_path_is_the_damped_m_step(short_pendulum, compiled, alpha0, c, first):
    """Every iteration: ``alpha_{i+1} = alpha_i / clip(E_i alpha_i / n_obs, c, 2 - c)``
    with ``E_i`` the expected cost under iteration ``i``'s posterior and ``n_obs = nz H +
    nzT``; ``first`` says which branch the first step takes (so each is exercised)."""
    task = short_pendulum
    assert task.nz * task.horizon + task.nzT == N_OBS
    sol = I2C(task, alpha=alpha0, alpha_damping=c, compiled=compiled).solve(iterations=5)
    a, E = sol.alpha_history, sol.expected_cost_history
    assert a.shape == (6,) and E.shape == (5,) and a[0] == alpha0
    assert np.all(np.isfinite(E) & (E > 0))
    for i in range(5):
        ratio = E[i] * a[i] / N_OBS
        assert a[i + 1] == pytest.approx(a[i] / min(max(ratio, c), 2.0 - c), rel=1e-12)
    ratio0 = E[0] * a[0] / N_OBS
    branch = 'low' if ratio0 < c else 'high' if ratio0 > 2.0 - c else 'free'
    assert branch == first, ratio0
    expected_first = {'free': N_OBS / E[0], 'low': a[0] / max(c, 1e-300),
                      'high': a[0] / (2.0 - c)}[first]
    assert a[1] == pytest.approx(expected_first, rel=1e-12)
    assert sol.alpha == a[-1]


@pytest.mark.parametrize('compiled', [True, False])
def test_freeze_keeps_alpha(short_pendulum, compiled):
    """``c = 1`` and ``alpha_adaptive=False`` both keep alpha at its start, exactly."""
    for options in ({'alpha_damping': 1.0}, {'alpha_adaptive': False}):
        sol = I2C(short_pendulum, alpha=0.3, compiled=compiled, **options).solve(iterations=5)
        assert np.all(sol.alpha_history == 0.3) and sol.alpha_history.shape == (6,)
        assert sol.expected_cost_history.shape == (5,)


@pytest.mark.parametrize('compiled', [True, False])
def test_alpha_ceiling_caps_the_m_step(short_pendulum, compiled):
    """``alpha_max`` bounds each M-step from above (unless alpha already started higher)."""
    options = {'alpha': 1e-4, 'alpha_damping': 0.0, 'compiled': compiled}
    free = I2C(short_pendulum, **options).solve(iterations=3)
    assert free.alpha_history[1] > 5e-3  # the free M-step jumps to about 1e-2
    capped = I2C(short_pendulum, alpha_max=5e-3, **options).solve(iterations=3)
    np.testing.assert_array_equal(capped.alpha_history[1:], 5e-3)


def test_expected_cost_matches_monte_carlo_of_the_posterior(lq_system):
    A, B, Q, R, Qf = lq_system
    task = tasks.linear_quadratic(A, B, Q, R, Qf, horizon=6, x0=[1.0, -1.0, 0.5],
                                  x0_cov=0.05 * np.eye(3), input_prior_cov=1.0)
    sol = I2C(task, mode='feedback', alpha=1.0, alpha_adaptive=False).solve(iterations=1)
    rng = np.random.default_rng(1)
    n = 200_000
    total = 0.0
    for t in range(6):
        s = rng.multivariate_normal(sol.joint_mean[t], sol.joint_cov[t], size=n)
        e = task.features(s[:, :3], s[:, 3:]) - task.z_target
        total += np.einsum('bi,ij,bj->b', e, task.W, e).mean()
    xT = rng.multivariate_normal(sol.state_mean[-1], sol.state_cov[-1], size=n)
    total += np.einsum('bi,ij,bj->b', xT, Qf, xT).mean()
    assert sol.expected_cost == pytest.approx(total, rel=5e-3)
