"""Joint-limit features, their chance tightening and the refusal of bad limit inputs."""
from __future__ import annotations

import numpy as np
import pytest

from i2c_ros.tasks.robots import joint_limits as jl

Z95 = 1.6448536269514722  # the standard normal's 0.95 quantile


def test_the_chance_margin_is_the_quantile_times_the_standard_deviation() -> None:
    std = np.array([0.0, 0.01, 0.2])
    assert jl.chance_margins(std, 0.95) == pytest.approx(Z95 * std, rel=1e-12)
    assert jl.chance_margins(std, 0.5) == pytest.approx(np.zeros(3), abs=1e-15)


def test_a_mean_on_the_tightened_bound_violates_with_probability_one_minus_p() -> None:
    std, upper = 0.03, 1.0
    mean = upper - float(jl.chance_margins(np.array(std), 0.9))
    p = jl.violation_probability(np.array([mean]), np.array([std]), -np.inf, upper)
    assert p == pytest.approx([0.1], rel=1e-9)


def test_the_violation_probability_is_the_normal_tail_of_both_sides() -> None:
    # N(0, 1) against [-1, 2]: Phi(-1) + 1 - Phi(2)
    p = jl.violation_probability(np.array([0.0, 5.0, 0.0]), np.array([1.0, 0.0, 0.0]),
                                 np.array([-1.0, -1.0, -1.0]), np.array([2.0, 2.0, 2.0]))
    assert p == pytest.approx([0.15865525393145707 + 0.022750131948179195, 1.0, 0.0],
                              rel=1e-12)
    unlimited = jl.violation_probability(np.array([3.0]), np.array([1.0]), -np.inf, np.inf)
    assert unlimited == pytest.approx([0.0])


def test_the_horizon_margin_is_the_largest_over_the_steps_per_joint() -> None:
    cov = np.zeros((3, 4, 4))
    cov[:, [0, 1, 2, 3], [0, 1, 2, 3]] = [[1e-4, 4e-4, 1.0, 0.0],
                                          [9e-4, 1e-4, 4.0, 0.0],
                                          [4e-4, 1e-4, 0.25, 0.0]]
    position, velocity = jl.horizon_margins(cov, 0.95)
    assert position == pytest.approx(Z95 * np.array([0.03, 0.02]))
    assert velocity == pytest.approx(Z95 * np.array([2.0, 0.0]))
    loose_position, _ = jl.horizon_margins(cov, 0.2)
    assert np.all(loose_position == 0.0)


def test_features_are_zero_inside_and_the_signed_violation_past_a_bound() -> None:
    bounds = (np.array([-1.0, -np.inf]), np.array([1.0, np.inf]), np.array([2.0, 3.0]))
    x = np.array([[0.5, 100.0, 1.9, -2.9],
                  [1.25, -100.0, -2.5, 3.5],
                  [-1.5, 0.0, 0.0, 0.0]])
    c = jl.features(x, bounds)
    assert c == pytest.approx(np.array([[0.0, 0.0, 0.0, 0.0],
                                        [0.25, 0.0, -0.5, 0.5],
                                        [-0.5, 0.0, 0.0, 0.0]]))
    assert np.diag(jl.jacobian(x[1], bounds)) == pytest.approx([1.0, 0.0, 1.0, 1.0])
    assert np.all(jl.jacobian(x[0], bounds) == 0.0)


def _limits() -> jl.JointLimits:
    return jl.JointLimits(np.array([-1.0, -2.0]), np.array([1.0, 2.0]), np.array([3.0, 4.0]),
                          0.1, 0.95, 7, np.array([0.05, 0.0]), np.array([0.5, 5.0]))


def test_bounds_take_the_margin_and_the_chance_margins_in() -> None:
    lo, up, speed = _limits().bounds()
    assert lo == pytest.approx([-0.85, -1.9])
    assert up == pytest.approx([0.85, 1.9])
    assert speed == pytest.approx([2.5, 0.0])


def test_planned_violation_is_against_the_urdf_limits() -> None:
    limits = _limits()
    mean = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -3.0, 0.0]])
    cov = np.tile(np.diag([0.04, 0.01, 1.0, 1.0]), (2, 1, 1))
    positions, velocities = jl.planned_violation(limits, mean, cov)
    assert positions[0, 0] == pytest.approx(0.5 + 0.5 * (1 - 1.0))  # mean on the limit
    assert positions[1, 0] == pytest.approx(2 * (1 - 0.9999997133484281), rel=1e-6)
    assert velocities[1, 0] == pytest.approx(0.5 + (1 - 0.9999999999999998), abs=1e-9)


@pytest.mark.parametrize('margin,confidence,weight,word', [
    (-0.1, None, 1.0, 'limit_margin'), (np.nan, None, 1.0, 'limit_margin'),
    (0.0, 0.0, 1.0, 'limit_confidence'), (0.0, 1.0, 1.0, 'limit_confidence'),
    (0.0, 1.5, 1.0, 'limit_confidence'), (0.0, None, 0.0, 'limit_weight')])
def test_bad_options_are_one_line(margin: float, confidence: float | None, weight: float,
                                  word: str) -> None:
    with pytest.raises(ValueError) as error:
        jl.check_options(margin, confidence, weight)
    assert word in str(error.value) and '\n' not in str(error.value)


def test_a_start_past_a_bound_and_a_closing_margin_are_refused() -> None:
    names, lower, upper = ('a', 'b'), np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    jl.check_start(names, np.array([0.95, 0.0]), lower, upper, 0.0)
    with pytest.raises(ValueError, match='start position 0.95 of a violates'):
        jl.check_start(names, np.array([0.95, 0.0]), lower, upper, 0.1)
    with pytest.raises(ValueError, match='closes the limits of a'):
        jl.check_start(names, np.zeros(2), lower, upper, 1.5)


def test_overridden_limits_by_name_and_lower_above_upper_refused() -> None:
    lo, up = jl.overridden(('a', 'b'), np.array([-1.0, -1.0]), np.array([1.0, 1.0]),
                           {'b': (-0.5, 0.25)})
    assert lo == pytest.approx([-1.0, -0.5]) and up == pytest.approx([1.0, 0.25])
    with pytest.raises(ValueError, match='lower 0.5 > upper 0.25'):
        jl.overridden(('a', 'b'), lo, up, {'a': (0.5, 0.25)})
    with pytest.raises(ValueError, match='not a planned joint'):
        jl.overridden(('a', 'b'), lo, up, {'c': (0.0, 1.0)})
