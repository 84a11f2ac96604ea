"""The baselines of the paper's Table 1 (method section 8), ROS-free.

- :func:`ilqr` - iLQR (CE, FB): box-DDP with Gauss-Newton cost Hessians.
- :func:`gps` - GPS (S, FB): KL-constrained linear-Gaussian trajectory optimisation.
- :func:`tpfc` - T-PFC (CE, FF): direct transcription with CasADi + IPOPT, executed with
  time-varying LQR feedback.

Each optimises the task's cost ``J`` (method section 1) on its dynamics and returns a
:class:`BaselineResult` whose ``policy`` is an executable
:class:`~i2c_ros.solver.policy.Policy`. The package attributes ``ilqr``, ``gps`` and ``tpfc``
are the solver functions (the modules stay importable as ``i2c_ros.baselines.<name>``).
"""
from __future__ import annotations

from i2c_ros.baselines.gps import GPSResult, gps
from i2c_ros.baselines.ilqr import ilqr
from i2c_ros.baselines.lqr import BaselineResult, deterministic_cost, feedback_policy, tvlqr
from i2c_ros.baselines.tpfc import tpfc

__all__ = ['BaselineResult', 'GPSResult', 'deterministic_cost', 'feedback_policy', 'gps',
           'ilqr', 'tpfc', 'tvlqr']

