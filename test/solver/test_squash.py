"""The squashed input u = squash(v) (i2c_ros.solver.squash)."""
import numpy as np

from i2c_ros.solver.squash import input_space, squash_inputs, unsquash

LO, HI = np.array([-2.0, 0.0, -np.inf]), np.array([1.0, 5.0, np.inf])


def test_squash_maps_into_the_box_with_unit_slope_at_its_centre():
    v = np.linspace(-50, 50, 1001)[:, None] * np.ones(3)
    u = squash_inputs(v, LO, HI)
    assert np.all(u[:, :2] >= LO[:2]) and np.all(u[:, :2] <= HI[:2])
    np.testing.assert_array_equal(u[:, 2], v[:, 2])  # an unbounded input is not squashed
    c = np.array([-0.5, 2.5, 0.0])
    h = 1e-6
    slope = (squash_inputs(c[None] + h, LO, HI) - squash_inputs(c[None] - h, LO, HI)) / (2 * h)
    np.testing.assert_allclose(slope[0, :2], 1.0, rtol=1e-8)
    inside = c[None, :2] + 0.9 * (u[:, :2] - c[None, :2])
    np.testing.assert_allclose(squash_inputs(unsquash(inside, LO[:2], HI[:2]), LO[:2], HI[:2]),
                               inside, atol=1e-9)


def test_input_space_is_the_first_order_controller_over_u():
    rng = np.random.default_rng(1)
    H, nx, nu = 4, 3, 3
    Kv = rng.standard_normal((H, nu, nx))
    mx = rng.standard_normal((H, nx))
    mv = 2.0 * rng.standard_normal((H, nu))
    kv = mv - np.einsum('tij,tj->ti', Kv, mx)
    S = np.broadcast_to(np.eye(nu), (H, nu, nu)).copy()
    Ku, ku, _, mu, _ = input_space(Kv, kv, S, mx, mv, S, LO, HI)
    np.testing.assert_allclose(mu, squash_inputs(mv, LO, HI))
    np.testing.assert_allclose(ku + np.einsum('tij,tj->ti', Ku, mx), mu)
    h = 1e-6
    for j in range(nx):
        dx = np.zeros(nx)
        dx[j] = h
        up = squash_inputs(kv + np.einsum('tij,tj->ti', Kv, mx + dx), LO, HI)
        down = squash_inputs(kv + np.einsum('tij,tj->ti', Kv, mx - dx), LO, HI)
        np.testing.assert_allclose(Ku[:, :, j], (up - down) / (2 * h), rtol=1e-5, atol=1e-8)
