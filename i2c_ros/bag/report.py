"""One self-contained HTML page of an analysis: a summary table and the figures inline.

The page loads nothing from elsewhere: the style sheet is inline and every figure is an
``<img>`` with a ``data:image/png;base64,...`` source.
"""
from __future__ import annotations

import base64
import html
import math
import os
from pathlib import Path
from typing import Any

from i2c_ros.bag.analysis import Analysis

TITLES = {
    'states_commands': 'States and commands (band: command +-2 sigma)',
    'phase_portrait': 'Phase portrait with planned trajectories',
    'solve_time_hist': 'Solve-time distribution',
    'diagnostics': 'Solve time, alpha and gate over time',
    'cost_per_second': 'Closed-loop cost per second',
}

ROWS = (
    ('task', 'Task', ''),
    ('dt_s', 'Task step dt', 's'),
    ('step_period_s', 'Stamp spacing of one simulator step', 's'),
    ('duration_s', 'Duration (log time)', 's'),
    ('message_count', 'Messages', ''),
    ('cost', 'Closed-loop cost J (running cost at dt, held commands)', ''),
    ('cost_steps', 'Steps of dt covered by the cost', ''),
    ('time_to_upright_s', 'Time to upright (|theta| < 0.2 rad, held >= 1 s or to the end)',
     's'),
    ('state_count', 'States', ''),
    ('state_period_ms_p50', 'State period p50', 'ms'),
    ('command_count', 'Commands', ''),
    ('command_mean', 'Command mean', ''),
    ('command_std', 'Command std', ''),
    ('command_min', 'Command min', ''),
    ('command_max', 'Command max', ''),
    ('saturation_fraction', 'Saturation fraction (|u| at a limit)', ''),
    ('command_latency_ms_p50', 'Command latency p50 (log time - state stamp)', 'ms'),
    ('command_latency_ms_p99', 'Command latency p99', 'ms'),
    ('command_latency_from_state_log_ms_p50', 'Latency from the state log time, p50', 'ms'),
    ('command_latency_from_state_log_ms_p99', 'Latency from the state log time, p99', 'ms'),
    ('command_sigma_mean', 'Mean command sigma', ''),
    ('plan_count', 'Plans', ''),
    ('solve_ms_p50', 'Solve time p50', 'ms'),
    ('solve_ms_p99', 'Solve time p99', 'ms'),
    ('solve_ms_max', 'Solve time max', 'ms'),
    ('iterations_mean', 'EM iterations per replan (mean)', ''),
    ('alpha_last', 'alpha (last)', ''),
    ('gate_inside_fraction', 'Gate inside (share of replans)', ''),
    ('replans', 'Replans', ''),
    ('overruns', 'Overruns', ''),
    ('rejected_states', 'Rejected states', ''),
    ('state_age_ms_p99', 'State age p99', 'ms'),
    ('truncated', 'Bag truncated', ''),
)

STYLE = """
body { font-family: sans-serif; margin: 24px; color: #222; max-width: 1150px; }
h1 { font-size: 22px; } h2 { font-size: 18px; margin-top: 28px; }
table { border-collapse: collapse; margin: 8px 0; }
td, th { border: 1px solid #bbb; padding: 3px 9px; text-align: left; font-size: 14px; }
th { background: #eee; } td.num { text-align: right; font-family: monospace; }
img { max-width: 100%; border: 1px solid #ddd; margin: 6px 0; }
.warn { color: #a40; }
"""


def _format(value: Any) -> str:
    """Format a summary value for a table cell."""
    if value is None:
        return '-'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        if not math.isfinite(value):
            return '-'
        return f'{value:.6g}'
    if isinstance(value, (list, tuple)):
        return ', '.join(_format(v) for v in value)
    return str(value)


def render_html(analysis: Analysis, pngs: dict[str, bytes]) -> str:
    """Return the page as a string (``pngs``: figure name -> PNG bytes)."""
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
    for key, label, unit in ROWS:
        parts.append(f'<tr><td>{esc(label)}</td><td class="num">{esc(_format(s.get(key)))}'
                     f'</td><td>{esc(unit)}</td></tr>')
    parts.append('</table>')
    parts.append('<h2>Topics</h2><table id="topics"><tr><th>topic</th><th>type</th>'
                 '<th>count</th><th>rate [Hz]</th></tr>')
    for name, t in (s.get('topics') or {}).items():
        parts.append(f'<tr><td>{esc(name)}</td><td>{esc(str(t.get("type", "")))}</td>'
                     f'<td class="num">{t["count"]}</td>'
                     f'<td class="num">{esc(_format(t.get("rate_hz")))}</td></tr>')
    parts.append('</table>')
    params = s.get('planner_parameters')
    if params:
        parts.append('<h2>Recorded planner parameters</h2><table id="parameters">'
                     '<tr><th>parameter</th><th>value</th></tr>')
        for name, value in sorted(params.items()):
            parts.append(f'<tr><td>{esc(name)}</td><td>{esc(_format(value))}</td></tr>')
        parts.append('</table>')
    for name, data in pngs.items():
        b64 = base64.b64encode(data).decode('ascii')
        title = TITLES.get(name, name)
        parts.append(f'<h2>{esc(title)}</h2>'
                     f'<img id="fig-{esc(name)}" alt="{esc(title)}" '
                     f'src="data:image/png;base64,{b64}">')
    parts.append('</body></html>')
    return '\n'.join(parts)


def write_report(analysis: Analysis, path: str | os.PathLike[str],
                 pngs: dict[str, bytes] | None = None) -> Path:
    """Write the page to ``path`` (rendering the figures unless given); returns the path."""
    if pngs is None:
        from i2c_ros.bag.plots import render

        pngs = render(analysis)
    out = Path(path)
    try:
        if out.parent and not out.parent.exists():
            out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(render_html(analysis, pngs), encoding='utf-8')
    except OSError as err:
        raise ValueError(f'cannot write the report {out}: {err.strerror or err}') from None
    return out


__all__ = ['render_html', 'write_report']
