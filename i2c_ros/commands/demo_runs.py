"""The demo's policy-mode figures and the median over several runs (``i2c-ros demo``).

:func:`policy_figures` reads the simulator's status in ``control_source: policy``: the
plant-side execution cost per step (``policy_step_us_*``, measured at the plant), the
policy's age when applied (``policy_age_ms_*``: the state's stamp minus the policy's start
stamp) and its latency (``policy_latency_ms_*``: received at the simulator minus its start
stamp); :func:`executor_figures` those of ``executor_node``. :func:`median_of_runs`
folds ``--runs N`` summaries into one.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from i2c_ros.wire import names


def number(text: Any) -> float | None:
    """``text`` as a finite float, else ``None``."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) else None


def policy_figures(s: dict[str, Any]) -> dict[str, Any]:
    """``control_source`` and, in policy mode, the policy path's figures (module docstring)."""
    simulator = s.get('simulator_status') or {}
    recorded = s.get('simulator_parameters') or {}
    source = str(simulator.get(names.CONTROL_SOURCE)
                 or recorded.get(names.CONTROL_SOURCE) or names.CONTROL_SOURCE_COMMAND)
    if source != names.CONTROL_SOURCE_POLICY:
        return {'control_source': source}
    status = {'policy_step_us_p50': names.POLICY_STEP_US,
              'policy_step_us_p99': names.POLICY_STEP_US_P99,
              'policy_step_cpu_us_p50': names.POLICY_STEP_CPU_US,
              'policy_age_ms_p50': names.POLICY_AGE_MS_P50,
              'policy_age_ms_p99': names.POLICY_AGE_MS_P99,
              'policy_gate_inside': names.POLICY_GATE_INSIDE}
    return {'control_source': source,
            **{key: number(simulator.get(name)) for key, name in status.items()},
            'policy_latency_ms_p50': s.get('policy_latency_ms_p50'),
            'policy_latency_ms_p99': s.get('policy_latency_ms_p99'),
            'policies': s.get('policy_count'), 'applied_inputs': s.get('applied_input_count'),
            names.POLICY_STALE_STEPS: int(simulator.get(names.POLICY_STALE_STEPS, 0) or 0)}


def executor_figures(s: dict[str, Any]) -> dict[str, Any]:
    """The executor's figures from its last status (``{}`` without ``executor_node``).

    Its latency, state received -> command published at the executor
    (``executor_latency_ms_*``), its commands from the policy, its zero-effort and start
    commands, the states it refused; ``control_source`` is then ``executor``.
    """
    status = s.get('executor_status')
    if not status:
        return {}
    counts = {f'executor_{key}': int(number(status.get(key)) or 0) for key in
              ('commands', 'zero_commands', 'start_commands', 'rejected_states')}
    return {'control_source': 'executor',
            names.EXECUTOR_LATENCY_MS_P50: number(status.get(names.COMMAND_LATENCY_MS_P50)),
            names.EXECUTOR_LATENCY_MS_P99: number(status.get(names.COMMAND_LATENCY_MS_P99)),
            **counts}


def median_of_runs(results: list[dict[str, Any]], load: list[float]) -> dict[str, Any]:
    """One summary of several runs: the median of each number over the runs that have it.

    A flag (``upright``) becomes the number of runs where it holds, text and lists are the
    first run's; ``per_run`` keeps every run's summary and ``load_average_1min`` the load
    before the first run and after each.
    """
    out: dict[str, Any] = {'runs': len(results)}
    for key, value in results[0].items():
        values = [r.get(key) for r in results]
        if isinstance(value, bool):
            out[key] = sum(bool(v) for v in values)
        elif isinstance(value, (int, float)) or value is None:
            numbers = [float(v) for v in values if isinstance(v, (int, float))
                       and not isinstance(v, bool)]
            out[key] = float(np.median(numbers)) if numbers else None
        elif key not in ('bag', 'exit_codes', 'final_state', 'report', 'plots', 'animation'):
            out[key] = value
    out['load_average_1min'] = [round(v, 2) for v in load]
    out['per_run'] = results
    return out


__all__ = ['executor_figures', 'median_of_runs', 'number', 'policy_figures']
