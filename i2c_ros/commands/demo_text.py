"""The demo's summary as text: a line per figure, with its label and unit (``i2c-ros demo``)."""
from __future__ import annotations

from typing import Any

from i2c_ros.analysis.limit_track import JOINT_LIMIT_VIOLATIONS, PLANNED_VIOLATION_MAX
from i2c_ros.wire import names

LINES = (
    ('task', 'task', ''),
    ('config', 'parameter file', ''),
    ('config_defaults', 'defaults', ''),
    ('runs', 'runs (medians below)', ''),
    ('engine', 'plant engine', ''),
    ('control_source', 'control source', ''),
    ('duration_s', 'duration', '{:.0f} s'),
    ('upright', 'upright', ''),
    ('time_to_upright_s', 'time to upright', '{:.2f} s'),
    ('reached', 'target reached', ''),
    ('final_position_error_m', 'final position error', '{:.4f} m'),
    ('max_position_error_last_s_m', 'max error, last second', '{:.4f} m'),
    ('time_to_target_s', 'time to target', '{:.2f} s'),
    ('goals', 'goals', ''),
    ('goals_refused', 'goals refused', ''),
    ('goal_latency_ms_p99', 'goal to replan p99', '{:.1f} ms'),
    (JOINT_LIMIT_VIOLATIONS, 'states past a limit', ''),
    (PLANNED_VIOLATION_MAX, 'planned violation max', '{:.3g}'),
    ('final_state', 'final state', ''),
    ('cost', 'closed-loop cost J', '{:,.0f}'),
    ('replan_hz', 'replan rate', '{:.1f} Hz'),
    ('solve_ms_p50', 'solve time p50', '{:.2f} ms'),
    ('solve_ms_p99', 'solve time p99', '{:.2f} ms'),
    ('command_latency_ms_p50', 'command latency p50', '{:.2f} ms'),
    ('command_latency_ms_p99', 'command latency p99', '{:.2f} ms'),
    ('round_trip_ms_p50', 'round trip p50', '{:.2f} ms'),
    ('round_trip_ms_p99', 'round trip p99', '{:.2f} ms'),
    ('states', 'states recorded', ''),
    ('commands', 'commands recorded', ''),
    ('rejected_messages', 'rejected messages', ''),
    ('overruns', 'replan overruns', ''),
    ('policy_step_us_p50', 'policy step at the plant p50', '{:.1f} us'),
    ('policy_step_us_p99', 'policy step at the plant p99', '{:.1f} us'),
    ('policy_step_cpu_us_p50', 'policy step CPU time p50', '{:.1f} us'),
    ('policy_age_ms_p50', 'policy age when applied p50', '{:.1f} ms'),
    ('policy_age_ms_p99', 'policy age when applied p99', '{:.1f} ms'),
    ('policy_latency_ms_p50', 'policy latency p50', '{:.2f} ms'),
    ('policy_latency_ms_p99', 'policy latency p99', '{:.2f} ms'),
    ('policy_gate_inside', 'policy gate inside', '{:.1%}'),
    (names.EXECUTOR_LATENCY_MS_P50, 'executor latency p50', '{:.2f} ms'),
    (names.EXECUTOR_LATENCY_MS_P99, 'executor latency p99', '{:.2f} ms'),
    ('executor_commands', 'executor commands', ''),
    ('policies', 'policies recorded', ''),
    ('applied_inputs', 'applied inputs recorded', ''),
    (names.POLICY_STALE_STEPS, 'steps on a stale policy', ''),
    ('load_average_1min', 'load average (1 min)', ''),
    ('bag', 'bag', ''),
    ('report', 'report', ''),
    ('plots', 'plots', ''),
    ('animation', 'animation', ''),
    ('exit_codes', 'exit codes', ''),
)
"""The summary's lines: key, label, format of a number (with its unit)."""

NOTES = ('command latency: planner, state received -> command published; round trip: '
         'simulator, state published -> command received (both over the whole run)')


def _text(value: Any, fmt: str) -> str:
    if value is None:
        return 'n/a'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, (int, float)) and fmt:
        return fmt.format(value)
    if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        from i2c_ros.commands.demo_goals import goals_text

        return goals_text(value)
    if isinstance(value, list) and all(isinstance(v, float) for v in value):
        return ', '.join(f'{v:.3f}' for v in value)
    if isinstance(value, dict) and 'text' in value:
        return str(value['text'])
    if isinstance(value, dict):
        return ', '.join(f'{k} {v}' for k, v in value.items())
    return str(value)


def format_summary(result: dict[str, Any]) -> str:
    """The summary as aligned lines with units and sensible rounding."""
    lines = [f'{label:>20}: {_text(result[key], fmt)}' for key, label, fmt in LINES
             if key in result]
    return '\n'.join([*lines, f'({NOTES})'])


__all__ = ['LINES', 'NOTES', 'format_summary']
