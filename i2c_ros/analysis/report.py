"""One self-contained HTML page of an analysis: a summary table and the figures inline.

The page loads nothing from elsewhere: the style sheet is inline, every figure is an
``<img>`` with a ``data:image/png;base64,...`` source, and the animation of the run
(:mod:`~i2c_ros.analysis.animation`), when given, one with a ``data:image/gif;base64,...``
source.
"""
from __future__ import annotations

import base64
import html
import math
import os
from pathlib import Path
from typing import Any

from i2c_ros.analysis.result import Analysis
from i2c_ros.solver.options import OPTIONS
from i2c_ros.tasks.outcome import UPRIGHT_HOLD_S, UPRIGHT_THRESHOLD
from i2c_ros.wire import names

TITLES = {
    'states_commands': 'States and commands (band: command +-2 sigma)',
    'phase_portrait': 'Phase portrait with planned trajectories',
    'latency': 'Command latency and round trip',
    'solve_time_hist': 'Solve-time distribution',
    'diagnostics': 'Solve time, alpha and gate over time',
    'cost_per_second': 'Closed-loop cost per second',
}
ANIMATION_TITLE = 'The run (drawn from the recorded states)'

ROWS = (
    ('task', 'Task', ''),
    ('dt_s', 'Task step dt', 's'),
    ('step_period_s', 'Stamp spacing of one simulator step', 's'),
    ('duration_s', 'Duration (log time)', 's'),
    ('message_count', 'Messages', ''),
    ('cost', 'Closed-loop cost J (running cost at dt, held commands)', ''),
    ('cost_steps', 'Steps of dt covered by the cost', ''),
    ('time_to_upright_s', f'Time to upright (|theta| < {UPRIGHT_THRESHOLD:g} rad, held >= '
     f'{UPRIGHT_HOLD_S:g} s or to the end)', 's'),
    ('state_count', 'States', ''),
    ('state_period_ms_p50', 'State period p50', 'ms'),
    ('command_count', 'Commands', ''),
    ('command_mean', 'Command mean', 'effort'),
    ('command_std', 'Command std', 'effort'),
    ('command_min', 'Command min', 'effort'),
    ('command_max', 'Command max', 'effort'),
    ('saturation_fraction', 'Commands at an input limit', '%'),
    ('command_latency_ms_p50', 'Command latency p50 (planner: state received -> command '
     'published)', 'ms'),
    ('command_latency_ms_p99', 'Command latency p99', 'ms'),
    ('round_trip_ms_p50', 'Round trip p50 (simulator: state published -> command received)',
     'ms'),
    ('round_trip_ms_p99', 'Round trip p99', 'ms'),
    ('command_sigma_mean', 'Mean command sigma', 'effort'),
    ('plan_count', 'Plans', ''),
    ('solve_ms_p50', 'Solve time p50', 'ms'),
    ('solve_ms_p99', 'Solve time p99', 'ms'),
    ('solve_ms_max', 'Solve time max', 'ms'),
    ('iterations_mean', 'EM iterations per replan (mean)', ''),
    ('alpha_last', 'alpha (last)', ''),
    ('gate_inside_fraction', 'Gate inside (share of replans)', '%'),
    ('replans', 'Replans', ''),
    ('replan_hz', 'Replan rate', 'Hz'),
    ('overruns', 'Overruns', ''),
    ('rejected_states', 'Rejected states', ''),
    ('state_age_ms_p99', 'State age p99', 'ms'),
    ('truncated', 'Bag truncated', ''),
)
"""Summary rows: key of the analysis, label, unit (``%``: a fraction shown as percent;
``effort``: the task's effort unit where there is one)."""

PLANT_ROWS = (('process_noise', 'Plant process noise (variance scale, times I)'),
              ('seed', 'Plant noise seed'), ('time_scale', 'Time scale (plant s per wall s)'))
"""Rows of the simulator's own parameters in the summary."""

NOTE = ('Latencies are over the whole run. A parameter value 0 marked "the task default" '
        "takes the task's own value (alpha, input_prior_cov, horizon, "
        'model_process_noise); alpha_max 0 means no ceiling. Changed from the default: bold.')

STYLE = """
body { font-family: sans-serif; margin: 24px; color: #222; max-width: 1150px; }
h1 { font-size: 22px; word-break: break-all; } h2 { font-size: 18px; margin-top: 28px; }
table { border-collapse: collapse; margin: 8px 0; }
td, th { border: 1px solid #bbb; padding: 3px 9px; text-align: left; font-size: 14px; }
th { background: #eee; } td.num { text-align: right; font-family: monospace; }
img { max-width: 100%; border: 1px solid #ddd; margin: 6px 0; }
.warn { color: #a40; } .note { color: #555; font-size: 13px; max-width: 900px; }
"""


def _format(value: Any, unit: str = '') -> str:
    """Format a summary value for a table cell (4 significant digits, % for fractions)."""
    if value is None:
        return '-'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        if not math.isfinite(value):
            return '-'
        if unit == '%':
            return f'{100 * value:.1f}'
        return f'{value:,.0f}' if abs(value) >= 1e4 else f'{value:.4g}'
    if isinstance(value, (list, tuple)):
        inner = ', '.join(_format(v) for v in value)
        return inner if len(value) == 1 else f'({inner})'
    return str(value)


def user_parameters(record: dict[str, Any] | None) -> dict[str, Any]:
    """A recorded parameter set without rclpy's own parameters and the run's constants."""
    return {k: v for k, v in sorted((record or {}).items())
            if not names.is_ros_parameter(k) and k not in names.RUN_CONSTANTS}


def _parameter_rows(params: dict[str, Any], defaults: bool) -> list[str]:
    esc = html.escape
    rows = []
    for name, value in params.items():
        opt = OPTIONS.get(name)
        shown = _format(value)
        if opt is not None and opt.zero and value == opt.zero_value:
            shown += f' ({opt.zero})'
        default = '' if opt is None else _format(opt.default)
        changed = opt is not None and value != opt.default
        cell = f'<b>{esc(shown)}</b>' if changed else esc(shown)
        rows.append(f'<tr><td>{esc(name)}</td><td>{cell}</td>'
                    + (f'<td>{esc(default)}</td>' if defaults else '') + '</tr>')
    return rows


def _goal_table(goals: list[dict[str, Any]]) -> list[str]:
    """The per-goal table (:mod:`~i2c_ros.analysis.goal_track`); nothing without goals."""
    if not goals:
        return []
    esc = html.escape
    rows = ['<h2>Goals</h2><table id="goals"><tr><th>goal</th><th>at [s]</th><th>reached</th>'
            '<th>time to reach [s]</th><th>position error [m]</th>'
            '<th>orientation error [rad]</th></tr>']
    for i, g in enumerate(goals, 1):
        cells = [_format(g.get('time_s')), 'yes' if g.get('reached') else 'no',
                 _format(g.get('time_to_reach_s')), _format(g.get('position_error_m')),
                 _format(g.get('orientation_error_rad'))]
        rows.append(f"<tr><td>{i} ({esc(str(g.get('kind')))})</td>"
                    + ''.join(f'<td class="num">{esc(c)}</td>' for c in cells) + '</tr>')
    rows.append('</table>')
    return rows


def _animation(gif: bytes | None) -> list[str]:
    """The animation's section (nothing without one)."""
    if not gif:
        return []
    b64 = base64.b64encode(gif).decode('ascii')
    title = html.escape(ANIMATION_TITLE)
    return [f'<h2>{title}</h2><img id="animation" alt="{title}" '
            f'src="data:image/gif;base64,{b64}">']


def render_html(analysis: Analysis, pngs: dict[str, bytes], gif: bytes | None = None) -> str:
    """Return the page as a string.

    ``pngs``: figure name -> PNG bytes; ``gif``: the animation, shown before the figures.
    """
    s = analysis.summary
    esc = html.escape
    parts = ['<!DOCTYPE html>', '<html lang="en"><head><meta charset="utf-8">',
             f'<title>i2c run: {esc(str(s.get("bag", "")))}</title>',
             f'<style>{STYLE}</style></head><body>',
             f'<h1>i2c closed-loop run: {esc(str(s.get("bag", "")))}</h1>']
    warnings = s.get('warnings') or []
    if warnings:
        parts.append('<h2>Warnings</h2><ul>')
        parts += [f'<li class="warn">{esc(str(w))}</li>' for w in warnings]
        parts.append('</ul>')
    parts.append('<h2>Summary</h2><table id="summary"><tr><th>quantity</th><th>value</th>'
                 '<th>unit</th></tr>')
    sim = s.get('simulator_parameters') or {}
    efforts = set(analysis.series.input_units)
    effort = efforts.pop() if len(efforts) == 1 else ''
    rows = [(label, _format(s.get(key), unit), effort if unit == 'effort' else unit)
            for key, label, unit in ROWS]
    rows += [(label, _format(sim[key]), '') for key, label in PLANT_ROWS if key in sim]
    plant = s.get('plant') or {}
    rows += [('Plant engine', ' '.join(str(plant[k]) for k in ('engine', 'version', 'integrator')
                                       if plant.get(k)), '')] if plant else []
    for label, value, unit in rows:
        parts.append(f'<tr><td>{esc(label)}</td><td class="num">{esc(value)}'
                     f'</td><td>{esc(unit)}</td></tr>')
    parts.append(f'</table><p class="note">{esc(NOTE)}</p>')
    parts.append('<h2>Topics</h2><table id="topics"><tr><th>topic</th><th>type</th>'
                 '<th>count</th><th>rate [Hz]</th></tr>')
    for name, t in (s.get('topics') or {}).items():
        parts.append(f'<tr><td>{esc(name)}</td><td>{esc(str(t.get("type", "")))}</td>'
                     f'<td class="num">{t["count"]}</td>'
                     f'<td class="num">{esc(_format(t.get("rate_hz")))}</td></tr>')
    parts.append('</table>')
    parts += _goal_table(s.get('goals') or [])
    for title, key, table_id, defaults in (
            ('Simulator parameters', 'simulator_parameters', 'simulator-parameters', False),
            ('Planner parameters', 'planner_parameters', 'parameters', True)):
        params = user_parameters(s.get(key))
        if params:
            parts.append(f'<h2>{title}</h2><table id="{table_id}"><tr><th>parameter</th>'
                         '<th>value</th>' + ('<th>default</th>' if defaults else '')
                         + '</tr>')
            parts += _parameter_rows(params, defaults)
            parts.append('</table>')
    parts += _animation(gif)
    for name, data in pngs.items():
        b64 = base64.b64encode(data).decode('ascii')
        title = TITLES.get(name, name)
        parts.append(f'<h2>{esc(title)}</h2>'
                     f'<img id="fig-{esc(name)}" alt="{esc(title)}" '
                     f'src="data:image/png;base64,{b64}">')
    parts.append('</body></html>')
    return '\n'.join(parts)


def write_report(analysis: Analysis, path: str | os.PathLike[str],
                 pngs: dict[str, bytes] | None = None, gif: bytes | None = None) -> Path:
    """Write the page to ``path`` (rendering the figures unless given); returns the path.

    ``gif``: the animation to show (none when ``None``).
    """
    if pngs is None:
        from i2c_ros.analysis.plots import render

        pngs = render(analysis)
    out = Path(path)
    try:
        if out.parent and not out.parent.exists():
            out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(render_html(analysis, pngs, gif), encoding='utf-8')
    except OSError as err:
        raise ValueError(f'cannot write the report {out}: {err.strerror or err}') from None
    return out


__all__ = ['render_html', 'write_report']
