"""GPS step adaptation: the ratio rule and its clips, the Laplace cost estimate."""
import numpy as np
import pytest

from i2c_ros.baselines.derivatives import CostQuadratic
from i2c_ros.baselines.gps_step import entropy, laplace_cost, step_multiplier


@pytest.mark.parametrize('predicted, actual, mult, want', [
    (10.0, 5.0, 1.0, 1.0),        # half the prediction realised: keep the step
    (10.0, 7.5, 2.0, 4.0),        # better than half: 10 / (2 * 2.5) = 2
    (10.0, -10.0, 1.0, 0.25),     # worse: 10 / 40
    (10.0, -1000.0, 1.0, 0.1),    # far worse: change clipped at 0.1
    (10.0, 12.0, 1.0, 5.0),       # better than predicted: change clipped at 5
    (10.0, 12.0, 4.0, 10.0),      # multiplier clipped at 10
    (10.0, -1000.0, 0.05, 0.01),  # multiplier clipped at 0.01
    (-3.0, -1.0, 1.0, 0.1),       # predicted no improvement: smallest change
    (np.nan, 1.0, 1.0, 0.1),
])
def test_step_multiplier(predicted, actual, mult, want):
    assert step_multiplier(predicted, actual, mult) == pytest.approx(want)


def test_laplace_cost_matches_monte_carlo_of_the_quadratic():
    rng = np.random.default_rng(3)
    H, nx, nu = 3, 2, 1
    n = nx + nu
    Hs = []
    for _ in range(H):
        M = rng.standard_normal((n, n))
        Hs.append(M @ M.T)
    Hs = np.array(Hs)
    MT = rng.standard_normal((nx, nx))
    cq = CostQuadratic(lx=rng.standard_normal((H, nx)), lu=rng.standard_normal((H, nu)),
                       lxx=Hs[:, :nx, :nx], luu=Hs[:, nx:, nx:], lux=Hs[:, nx:, :nx],
                       lx_T=rng.standard_normal(nx), lxx_T=MT @ MT.T, cost=2.5)
    ref_x, ref_u = rng.standard_normal((H + 1, nx)), rng.standard_normal((H, nu))
    K, k = rng.standard_normal((H, nu, nx)), rng.standard_normal((H, nu))
    C = np.full((H, nu, nu), 0.4)
    mu_x = rng.standard_normal((H + 1, nx))
    S_x = np.repeat((0.2 * np.eye(nx))[None], H + 1, 0)
    got = laplace_cost(cq, ref_x, ref_u, K, k, C, mu_x, S_x)
    N = 400000
    x = mu_x[:, None, :] + np.sqrt(0.2) * rng.standard_normal((H + 1, N, nx))
    u = np.einsum('tij,tbj->tbi', K, x[:H]) + k[:, None] + np.sqrt(0.4) * rng.standard_normal(
        (H, N, nu))
    d = np.concatenate([x[:H] - ref_x[:H, None], u - ref_u[:, None]], axis=2)
    g = np.concatenate([cq.lx, cq.lu], axis=1)
    run = np.einsum('tbi,ti->b', d, g) + 0.5 * np.einsum('tbi,tij,tbj->b', d, Hs, d)
    dT = x[H] - ref_x[H]
    term = dT @ cq.lx_T + 0.5 * np.einsum('bi,ij,bj->b', dT, cq.lxx_T, dT)
    assert got == pytest.approx(2.5 + np.mean(run + term), rel=5e-3)


def test_entropy_of_gaussian_controller():
    C = np.array([[[2.0]], [[0.5]]])
    assert entropy(C) == pytest.approx(np.log(2 * np.pi * np.e) + 0.5 * np.log(1.0))
