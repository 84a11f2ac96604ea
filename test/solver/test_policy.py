"""The expert controller's gate (method section 4)."""
import numpy as np
import pytest
from scipy.stats import chi2

from i2c_ros.solver.policy import Policy, chi2_threshold


def _policy(expert=True, p=0.95):
    H, nx, nu = 3, 2, 1
    pol = Policy(K=np.tile([[[-2.0, -1.0]]], (H, 1, 1)), k=np.full((H, nu), 0.5),
                 Sigma=np.full((H, nu, nu), 0.01), mx=np.zeros((H, nx)),
                 Sx=np.tile(np.diag([0.04, 0.09]), (H, 1, 1)), mu=np.full((H, nu), 1.5),
                 Su=np.full((H, nu, nu), 0.3), u_min=np.array([-10.0]),
                 u_max=np.array([10.0]))
    return pol.gated(expert, p)


def test_threshold_is_the_chi_squared_quantile_of_the_state_dimension():
    assert chi2_threshold(0.95, 2) == pytest.approx(5.991, abs=1e-3)
    assert chi2_threshold(0.95, 4) == pytest.approx(chi2.ppf(0.95, 4))
    with pytest.raises(ValueError):
        chi2_threshold(1.0, 2)


def test_inside_the_region_the_feedback_applies():
    pol = _policy()
    x = np.array([0.3, -0.2])  # d' S^-1 d = 2.25 + 0.44 < 5.99
    a = pol.act(1, x)
    assert a.inside
    np.testing.assert_allclose(a.u, 0.5 + (-2.0 * 0.3 - 1.0 * -0.2))
    np.testing.assert_allclose(a.cov, [[0.01]])


def test_outside_the_region_the_open_loop_input_applies():
    pol = _policy()
    x = np.array([0.5, 0.0])  # 6.25 > 5.99
    a = pol.act(1, x)
    assert not a.inside
    np.testing.assert_allclose(a.u, 1.5)
    np.testing.assert_allclose(a.cov, [[0.3]])
    assert _policy(p=0.99).act(1, x).inside


def test_linear_policy_has_no_gate_and_clips():
    pol = _policy(expert=False)
    a = pol.act(0, np.array([-100.0, 0.0]))
    assert a.inside
    assert a.u[0] == 10.0
