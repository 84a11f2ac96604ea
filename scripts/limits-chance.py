"""One variant of ``ur5_reach_limited``: its plan, chance margins and 100 noisy rollouts.

    python scripts/limits-chance.py LABEL TASK_ARGS_JSON [SOLVER_OPTIONS_JSON]

Builds ``ur5_reach_limited`` with ``TASK_ARGS_JSON`` (e.g. ``'{"limit_confidence": 0.8}'``
or ``'{"joint_limits": false}'``), solves 100 iterations with the chance tightening
(:func:`i2c_ros.solver.limits.solve_within_limits`) and prints one JSON line: the solve
time, the expected cost, the plan's lowest shoulder-lift position, the largest planned
probability of violation and the applied chance margins, and of 100 rollouts (seed 0) the
rollouts and states past the URDF position limits (of the task without limit features,
:func:`i2c_ros.tasks.outcome.joint_limit_violations`), the worst shoulder lift, the mean
final distance to the target, the cost J (without limit features) p10 / p50 / p90 and the
largest joint speed over its URDF limit (docs/results/limits.md).
"""
import json
import sys
import time

import numpy as np

from i2c_ros import tasks
from i2c_ros.evaluation.rollouts import rollout
from i2c_ros.solver.i2c import I2C
from i2c_ros.solver.limits import planned_violation, solve_within_limits
from i2c_ros.tasks.outcome import joint_limit_violations


def main() -> None:
    """Print the figures of the module docstring."""
    label, args = sys.argv[1], json.loads(sys.argv[2])
    options = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
    task = tasks.make('ur5_reach_limited', args)
    ref = tasks.make('ur5_reach_limited', {'joint_limits': False})
    lower = np.array([lo for lo, _ in ref.position_limits])
    upper = np.array([up for _, up in ref.position_limits])
    start = time.time()
    solver, sol = solve_within_limits(I2C(task, **options), 100)
    q = sol.state_mean[:, :6]
    out: dict[str, object] = dict(label=label, args=args, options=options,
                                  solve_s=round(time.time() - start, 1),
                                  expected_cost=sol.expected_cost,
                                  plan_q2_min=float(q[:, 1].min()))
    if task.joint_limits is not None:
        pv, vv = planned_violation(solver, sol)
        out['planned_violation_max'] = float(max(pv.max(), vv.max()))
        out['chance_position_margin'] = solver.task.joint_limits.chance_position.round(5).tolist()
    r = rollout(task, sol.policy, 100, seed=0)
    states = r.states[:, :, :6]
    per = [joint_limit_violations(s, lower, upper) for s in states]
    out['rollouts_violating'] = int(sum(p > 0 for p in per))
    out['states_violating'] = int(sum(per))
    out['worst_q2'] = float(states[:, :, 1].min())
    k = task.target_position_index
    p = task.phi(r.states[:, -1])[:, k:k + 3]
    out['final_err_mean_m'] = float(np.linalg.norm(p - task.z_target[k:k + 3], axis=1).mean())
    cost = ref.cost(r.states, r.inputs)
    out['p10_p50_p90_J'] = np.percentile(cost, [10, 50, 90]).round(2).tolist()
    out['rollout_vmax_over_limit'] = float((np.abs(r.states[:, :, 6:])
                                            / np.array(ref.velocity_limits)).max())
    print(json.dumps(out))


if __name__ == '__main__':
    main()
