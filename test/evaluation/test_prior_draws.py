"""Input-prior draws: each seed is its own optimisation, and the spread summarises them."""
import numpy as np
import pytest

from i2c_ros.evaluation.prior_draws import Draw, solve_draws, spread


def test_each_prior_seed_is_a_different_optimisation_on_the_same_rollouts():
    draws = solve_draws('pendulum', [0, 1, 0], iterations=15, solver_options={},
                        rollouts=8, task_options={'horizon': 40})
    assert [d.prior_seed for d in draws] == [0, 1, 0]
    assert draws[0].percentiles == draws[2].percentiles
    assert draws[0].percentiles != draws[1].percentiles
    for d in draws:
        assert d.percentiles[0] <= d.percentiles[1] <= d.percentiles[2]
        assert -1.0 <= d.final_cos_theta <= 1.0


def test_spread_is_median_min_max_per_percentile():
    draws = [Draw(0, (1.0, 2.0, 9.0), 1.0), Draw(1, (3.0, 4.0, 5.0), 1.0),
             Draw(2, (2.0, 8.0, 7.0), 1.0)]
    out = spread(draws)
    np.testing.assert_array_equal(out['median'], [2.0, 4.0, 7.0])
    np.testing.assert_array_equal(out['min'], [1.0, 2.0, 5.0])
    np.testing.assert_array_equal(out['max'], [3.0, 8.0, 9.0])


def test_spread_of_nothing_is_an_error():
    with pytest.raises(ValueError, match='no draws'):
        spread([])
