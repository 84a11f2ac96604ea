"""``ur5_reach_limited`` in closed loop without ROS: the node's replanning cycle, offline.

    python scripts/limits-loop.py [PLANNER_PARAMETERS_JSON] [TASK_ARGS_JSON]

The planner parameters of ``config/ur5_reach_limited.yaml`` (changed by the JSON, e.g.
``'{"predict_ahead": true}'``), 4 s of the noisy plant (the simulator's process noise)
under each plan for one replan period (the first solved cold from the first state, after a
warm-up, as the node starts), then a replan from the state reached
(:class:`i2c_ros.evaluation.benchmarks.OfflineLoop`). Prints one JSON line: the states past
a URDF position limit (:func:`i2c_ros.tasks.outcome.joint_limit_violations`), the lowest
shoulder lift, the final distance to the target and whether it was reached
(:func:`i2c_ros.tasks.outcome.reach`).
"""
import json
import sys

import numpy as np

from i2c_ros import tasks
from i2c_ros.evaluation.benchmarks import OfflineLoop, planner_parameters
from i2c_ros.numerics import jit
from i2c_ros.planner.receding_horizon import RecedingHorizon
from i2c_ros.tasks import outcome

STEPS = 200


def main() -> None:
    """Print the figures of the module docstring."""
    changes = json.loads(sys.argv[1]) if len(sys.argv) > 1 else {}
    task_args = json.loads(sys.argv[2]) if len(sys.argv) > 2 else {}
    jit.setup()
    params, sim = planner_parameters('ur5_reach_limited')
    params.update(changes)
    task = tasks.make('ur5_reach_limited', task_args)
    planner = RecedingHorizon(task, params)
    planner.warm_up()
    warm = planner.first_plan(np.asarray(task.x0, dtype=float), 0)  # as the node starts
    period = 1.0 / float(params['replan_rate'])
    loop = OfflineLoop(task, task, planner, warm, period, max(1, round(period / task.dt)),
                       round(task.dt * 1e9), np.random.default_rng(0),
                       float(np.sqrt(sim['process_noise'])))
    x, stamp, xs = np.asarray(task.x0, dtype=float), 0, [np.asarray(task.x0, dtype=float)]
    while len(xs) <= STEPS:
        x, stamp = loop.run_period(x, stamp, xs)
        planner.replan(x, stamp)
    X = np.array(xs)
    n = len(task.joint_names)
    lower = np.array([lo for lo, _ in task.position_limits])
    upper = np.array([up for _, up in task.position_limits])
    r = outcome.reach(task, np.arange(len(X)) * task.dt, X, outcome.REACH_TOLERANCE_M)
    assert r is not None
    print(json.dumps(dict(changes=changes, task_args=task_args,
                          violations=outcome.joint_limit_violations(X[:, :n], lower, upper),
                          shoulder_lift_min=float(X[:, 1].min()),
                          final_error_m=r.final_error_m, reached=r.reached)))


if __name__ == '__main__':
    main()
