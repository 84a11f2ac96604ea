"""E-step kernels: the joint prior of each mode and its expert gate (method section 2)."""
import numpy as np
import pytest

from i2c_ros.solver import cells, constants

NX, NU = 2, 1
SBX = np.diag([0.04, 0.09])
SBUX = np.array([[0.02, -0.03]])
PM = np.array([0.0, 0.0, 1.5])
PS = np.block([[SBX, SBUX.T], [SBUX, np.array([[0.5]])]])
KB = SBUX @ np.linalg.inv(SBX)


def _prior(mode, gate, mx, thresh=5.991):
    m_s, S_s = np.empty(3), np.empty((3, 3))
    Sx = 0.01 * np.eye(2)
    work = cells.workspace(3, 4, 3)
    w = cells.joint_prior(mode, gate, thresh, mx, Sx, PM, PS, m_s, S_s, work)
    return w, m_s, S_s, Sx


def test_feedback_prior_is_the_previous_conditional_propagated():
    mx = np.array([0.3, -0.2])
    w, m_s, S_s, Sx = _prior(constants.FB, constants.GATE_CHI2, mx)
    assert w == 1.0
    np.testing.assert_allclose(m_s[2], PM[2] + KB @ mx)
    np.testing.assert_allclose(S_s[2:, :2], KB @ Sx)
    np.testing.assert_allclose(S_s[2, 2], 0.5 - KB @ SBUX.T + KB @ Sx @ KB.T)


@pytest.mark.parametrize(('mx', 'inside'), [(np.array([0.3, -0.2]), True),
                                            (np.array([0.5, 0.0]), False)])
def test_expert_gate_applies_feedback_only_inside_the_region(mx, inside):
    w, m_s, S_s, _ = _prior(constants.EXPERT, constants.GATE_CHI2, mx)
    assert w == (1.0 if inside else 0.0)
    if inside:
        np.testing.assert_allclose(m_s[2], PM[2] + KB @ mx)
    else:
        assert m_s[2] == PM[2] and S_s[2, 2] == 0.5
        np.testing.assert_array_equal(S_s[2, :2], 0.0)


def test_soft_weight_is_the_research_codes():
    mx = np.array([0.5, 0.0])
    w, m_s, _, Sx = _prior(constants.EXPERT, constants.GATE_SOFT, mx)
    d = mx - PM[:2]
    assert w == pytest.approx(np.exp(-0.5 * d @ np.linalg.solve(SBX + Sx, d)))
    np.testing.assert_allclose(m_s[2], PM[2] + w * KB @ mx)


def test_open_loop_prior_ignores_the_previous_cross_covariance():
    w, m_s, S_s, Sx = _prior(constants.FF, constants.GATE_CHI2, np.array([0.3, -0.2]))
    np.testing.assert_array_equal(S_s[2, :2], 0.0)
    assert m_s[2] == PM[2] and S_s[2, 2] == 0.5
    np.testing.assert_array_equal(S_s[:2, :2], Sx)
