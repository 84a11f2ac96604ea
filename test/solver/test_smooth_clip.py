"""The smooth clip u = smooth_clip(v) (i2c_ros.solver.smooth_clip, rule ``smooth``)."""
import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.solver.clamp import TOLERANCE, clamped_inputs
from i2c_ros.solver.constants import BOUNDS_SMOOTH
from i2c_ros.solver.i2c import I2C
from i2c_ros.solver.smooth_clip import smooth_clip_inputs, smooth_clip_slopes, smooth_unclip
from i2c_ros.solver.squash import input_space, squash_inputs, squash_rows, squash_slopes

LO, HI = np.array([-2.0, 0.0, -np.inf]), np.array([1.0, 5.0, np.inf])
F = 0.1  # margin fraction: m = 0.3 and 0.5 (the default is 0.05)


def test_the_identity_inside_the_margins_and_strictly_inside_the_box_beyond():
    v = np.linspace(-50, 50, 2001)[:, None] * np.ones(3)
    u = smooth_clip_inputs(v, LO, HI, F)
    m = F * (HI[:2] - LO[:2])
    inner = (v[:, :2] >= LO[:2] + m) & (v[:, :2] <= HI[:2] - m)
    np.testing.assert_array_equal(u[:, :2][inner], v[:, :2][inner])
    assert np.all(u[:, :2] >= LO[:2]) and np.all(u[:, :2] <= HI[:2])
    assert np.all(np.diff(u[:, :2], axis=0) >= 0.0)
    np.testing.assert_array_equal(u[:, 2], v[:, 2])  # an unbounded input is not mapped
    # saturating: far beyond the margin the input is at the bound
    far = smooth_clip_inputs(np.array([[40.0, 40.0, 0.0], [-40.0, -40.0, 0.0]]), LO, HI, F)
    np.testing.assert_allclose(far[:, :2], [HI[:2], LO[:2]], atol=1e-12)


def test_c1_at_the_joins_and_the_slope_is_the_derivative():
    m = F * (HI[:2] - LO[:2])
    h = 1e-7
    for join in (LO[:2] + m, HI[:2] - m):
        for side in (-1e-4, 1e-4):
            v = np.append(join + side, 0.0)[None]
            fd = (smooth_clip_inputs(v + h, LO, HI, F) - smooth_clip_inputs(v - h, LO, HI, F))
            np.testing.assert_allclose(fd[0, :2] / (2 * h), smooth_clip_slopes(v, LO, HI, F)[0, :2],
                                       rtol=1e-5)
            np.testing.assert_allclose(smooth_clip_slopes(v, LO, HI, F)[0, :2], 1.0, atol=1e-3)
    v = np.array([[2.0, 7.0, 3.0]])
    fd = (smooth_clip_inputs(v + h, LO, HI, F) - smooth_clip_inputs(v - h, LO, HI, F)) / (2 * h)
    np.testing.assert_allclose(fd, smooth_clip_slopes(v, LO, HI, F), rtol=1e-5)
    assert np.all(smooth_clip_slopes(v, LO, HI, F)[0, :2] < 0.05)


def test_the_inverse_and_the_compiled_map_agree_with_the_numpy_one():
    rng = np.random.default_rng(3)
    v = 6.0 * rng.standard_normal((200, 3))
    u = smooth_clip_inputs(v, LO, HI, F)
    inside = np.all(np.abs(u[:, :2] - np.clip(u[:, :2], LO[:2] + 1e-6, HI[:2] - 1e-6)) == 0,
                    axis=1)
    np.testing.assert_allclose(smooth_unclip(u, LO, HI, F)[inside], v[inside], atol=1e-6)
    compiled = np.empty_like(v)
    squash_rows(v, LO, HI, compiled, BOUNDS_SMOOTH, F)
    np.testing.assert_allclose(compiled, u, rtol=1e-14, atol=1e-14)
    np.testing.assert_array_equal(squash_inputs(v, LO, HI, BOUNDS_SMOOTH, F), u)
    np.testing.assert_array_equal(squash_slopes(v, LO, HI, BOUNDS_SMOOTH, F),
                                  smooth_clip_slopes(v, LO, HI, F))


def test_a_margin_of_half_the_width_is_two_joined_tails():
    lo, hi = np.array([-1.0]), np.array([1.0])
    v = np.array([[-1e-3], [0.0], [1e-3]])
    u = smooth_clip_inputs(v, lo, hi, 0.9)  # capped at half the width
    np.testing.assert_allclose(u[:, 0], [-1e-3, 0.0, 1e-3], atol=1e-6)
    np.testing.assert_allclose(smooth_clip_slopes(v, lo, hi, 0.9)[:, 0], 1.0, atol=1e-3)


def test_input_space_over_the_smooth_clip_has_no_feedback_in_saturation():
    H, nx, nu = 3, 2, 3
    rng = np.random.default_rng(1)
    Kv = rng.standard_normal((H, nu, nx))
    mx = rng.standard_normal((H, nx))
    mv = np.array([[0.0, 2.5, 1.0], [30.0, -30.0, 1.0], [-2.0, 4.4, 1.0]])
    eye = np.broadcast_to(np.eye(nu), (H, nu, nu)).copy()
    Ku, ku, _, mu, _ = input_space(Kv, mv, eye, mx, mv, eye, LO, HI, BOUNDS_SMOOTH, F)
    np.testing.assert_allclose(mu, smooth_clip_inputs(mv, LO, HI, F))
    np.testing.assert_allclose(ku + np.einsum('tij,tj->ti', Ku, mx), mu)
    np.testing.assert_array_equal(Ku[0], Kv[0])  # inside the margins: the gains of v
    assert np.abs(Ku[1, :2]).max() < 1e-9 * np.abs(Kv[1, :2]).max()  # saturated
    np.testing.assert_array_equal(Ku[:, 2], Kv[:, 2])


LIMIT = 1.0


def _task():
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.005], [0.1]])
    return tasks.linear_quadratic(A, B, np.diag([10.0, 1.0]), np.array([[0.01]]),
                                  np.diag([100.0, 10.0]), 8, np.array([2.0, 0.0]),
                                  u_min=-LIMIT, u_max=LIMIT, input_prior_cov=4.0)


def _solve(compiled=True, inference='cubature'):
    return I2C(_task(), inference=inference, mode='feedback', alpha=1.0,
               alpha_adaptive=False, input_bounds='smooth', compiled=compiled).solve(40)


@pytest.mark.parametrize('inference', ['cubature', 'linearize'])
def test_the_posterior_and_the_controller_respect_the_bounds(inference):
    """The double integrator's optimum saturates (clip: means about 1.9 times the bound)."""
    sol = _solve(inference=inference)
    assert np.abs(sol.input_mean).max() <= LIMIT
    assert np.abs(sol.input_mean).max() >= 0.99 * LIMIT  # and uses them
    policy = sol.policy
    clamped = clamped_inputs(policy.mu, np.array([-LIMIT]), np.array([LIMIT]), TOLERANCE)
    assert clamped.any() and np.all(policy.K[clamped] == 0.0)
    rng = np.random.default_rng(0)
    for t in range(policy.horizon):
        for x in policy.mx[t] + 0.3 * rng.standard_normal((20, 2)):
            assert abs(policy.act(t, x).u[0]) <= LIMIT


def test_compiled_and_numpy_paths_agree():
    a, b = _solve(), _solve(compiled=False)
    np.testing.assert_allclose(a.joint_mean, b.joint_mean, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.policy.K, b.policy.K, rtol=1e-8, atol=1e-9)
