"""The replan figures of the planner status ``i2c_planner`` (``/diagnostics``).

The planner node assembles its status from these, the control side's
(:meth:`~i2c_ros.ros.control.ControlSide.status_values`), the goals'
(:meth:`~i2c_ros.ros.goal_input.GoalInput.status_values`) and its counters.
"""
from __future__ import annotations

from i2c_ros.planner.receding_horizon import ReplanResult
from i2c_ros.ros.latency import LatencyHistogram
from i2c_ros.wire import names

NAN = float('nan')


def replan_values(task_name: str, r: ReplanResult | None,
                  solve: LatencyHistogram) -> dict[str, object]:
    """The last replan's figures (``r``; ``None`` before the first) and the run's solve times."""
    return {
        names.TASK: task_name,
        names.SOLVE_MS: r.solve_ms if r else NAN,
        names.SOLVE_MS_P50: solve.percentile(50), names.SOLVE_MS_P99: solve.percentile(99),
        names.SOLVE_MS_MAX: solve.max if solve.count else NAN,
        names.ITERATIONS: r.iterations if r else 0,
        names.ALPHA: r.plan.solution.alpha if r else NAN,
        names.EXPECTED_COST: r.plan.solution.expected_cost if r else NAN,
        names.PLANNED_VIOLATION_MAX: r.planned_violation_max if r else NAN,
        'cold_start': bool(r.cold) if r else True,
        'shift': r.shift if r else 0,
    }


__all__ = ['replan_values']
