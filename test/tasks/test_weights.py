"""The named cost weights and the one function that builds Q, R and Qf from them."""
from __future__ import annotations

import numpy as np
import pytest

from i2c_ros.tasks.weights import WEIGHT_NAMES, CostWeights, WeightError, weight_matrices


def test_weight_matrices_lay_the_weights_on_the_features() -> None:
    w = CostWeights(position_weight=3.0, orientation_weight=2.0, joint_weight=0.5,
                    velocity_weight=0.25, torque_weight=4.0, terminal_scale=10.0)
    u_max = np.array([2.0, 4.0])
    Q, R, Qf = weight_matrices(w, 2, u_max, 3, 9, orientation_active=True)
    expected = np.r_[[0.5] * 2, [0.25] * 2, [3.0] * 3, [2.0] * 9]
    np.testing.assert_array_equal(np.diag(Q), expected)
    np.testing.assert_array_equal(Q, np.diag(np.diag(Q)))
    np.testing.assert_array_equal(np.diag(R), [1.0, 0.25])
    np.testing.assert_array_equal(Qf, 10.0 * Q)
    idle, _, _ = weight_matrices(w, 2, u_max, 3, 9, orientation_active=False)
    np.testing.assert_array_equal(np.diag(idle)[7:], 0.0)
    np.testing.assert_array_equal(np.diag(idle)[:7], expected[:7])


@pytest.mark.parametrize('name', WEIGHT_NAMES)
@pytest.mark.parametrize('value', [-1.0, np.nan, np.inf, 'big', True])
def test_a_bad_weight_is_one_line_naming_it(name: str, value: object) -> None:
    with pytest.raises(WeightError) as error:
        CostWeights().updated({name: value})
    text = str(error.value)
    assert name in text and '\n' not in text


def test_unknown_weight_names_are_refused() -> None:
    with pytest.raises(WeightError, match="unknown cost weights \\['speed_weight'\\]"):
        CostWeights().updated({'speed_weight': 1.0})
    assert CostWeights().updated({'joint_weight': 2}).joint_weight == 2.0
    assert CostWeights().values()['terminal_scale'] == 10.0
