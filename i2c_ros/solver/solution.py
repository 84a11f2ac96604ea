"""The result of a solve: posterior arrays over the horizon, the policy and the EM history.

Method section 2 ("Controller": the policy read out of the posterior) and section 5
(the alpha path and the expected cost of each iteration).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from i2c_ros.solver.policy import Policy


@dataclass
class Solution:
    """The result of :meth:`I2C.solve`: arrays over the horizon and the EM history."""

    policy: Policy
    state_mean: np.ndarray          # (H+1, nx) posterior means of x_0..x_H
    state_cov: np.ndarray           # (H+1, nx, nx)
    input_mean: np.ndarray          # (H, nu)
    input_cov: np.ndarray           # (H, nu, nu) posterior input marginal
    input_cov_conditional: np.ndarray  # (H, nu, nu) Sigma_{u|x}
    joint_mean: np.ndarray          # (H, n) posterior joint [x; u]
    joint_cov: np.ndarray           # (H, n, n)
    terminal_prediction: tuple[np.ndarray, np.ndarray]  # forward prediction of x_H
    alpha: float
    alpha_history: np.ndarray       # alpha used by each iteration, then the final one
    expected_cost_history: np.ndarray  # expected cost under each iteration's posterior
    gate_weights: np.ndarray        # (H,) w of the last E-step's joint prior
    iterations: int
    seconds: float
    x0: np.ndarray
    x0_cov: np.ndarray
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def ms_per_iteration(self) -> float:
        """Mean wall time of one EM iteration in milliseconds."""
        return 1e3 * self.seconds / max(self.iterations, 1)

    @property
    def expected_cost(self) -> float:
        """Expected cost under the final posterior."""
        return float(self.expected_cost_history[-1]) if self.expected_cost_history.size else \
            float('nan')
