"""Figures of an :class:`~i2c_ros.analysis.result.Analysis` as PNG bytes (matplotlib, Agg).

Every axis says its unit (states and efforts in the task's units where known, see
:meth:`~i2c_ros.analysis.result.Series.describe`); the states plot marks the upright angle and
the time to upright, the latency plot shows both latencies of :mod:`i2c_ros.wire.names`.

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas directly (no
``pyplot``, no global state, safe without a display). A figure whose data is absent says
so in its middle rather than being left out, so the set of files is always the same.
"""
from __future__ import annotations

import io
import os
from collections.abc import Callable
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import ScalarFormatter

from i2c_ros.analysis.result import Analysis
from i2c_ros.tasks import outcome
from i2c_ros.wire import names
from i2c_ros.wire.names import PLANNER_STATUS

FIGURES = ('states_commands', 'phase_portrait', 'latency', 'solve_time_hist', 'diagnostics',
           'cost_per_second')
TIME_LABEL = 'time since the first message [s]'


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _no_data(fig: Figure, text: str) -> Figure:
    ax = fig.add_subplot(1, 1, 1)
    ax.text(0.5, 0.5, text, ha='center', va='center', fontsize=14, color='0.4')
    ax.set_axis_off()
    return fig


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format='png')
    return buf.getvalue()


def _label(name: str, units: tuple[str, ...], i: int) -> str:
    unit = units[i] if i < len(units) else ''
    return f'{name} [{unit}]' if unit else name


def upright_time(a: Analysis) -> float | None:
    """The time to upright on the plots' time axis (log seconds), or ``None``.

    The analysis gives it (the rule of :mod:`i2c_ros.tasks.outcome`) in plant seconds since
    the first state; one plant step of ``dt`` spans ``step_period`` of stamp (and log) time.
    """
    s, t_up = a.series, a.summary.get('time_to_upright_s')
    dt, period = a.summary.get('dt_s'), a.summary.get('step_period_s')
    if t_up is None or not s.state_t.size:
        return None
    return float(s.state_t[0] + t_up * (period / dt if dt and period else 1.0))


def _upright_levels(values: np.ndarray) -> list[float]:
    """The upright angles within the range of ``values``, widened by 1/20 turn each way.

    The angles are those of :func:`i2c_ros.tasks.outcome.upright_angles`.
    """
    margin = 0.1 * np.pi
    return outcome.upright_angles(float(np.nanmin(values)) - margin,
                                  float(np.nanmax(values)) + margin)


def states_commands(a: Analysis) -> Figure:
    """Every state component and command against time; upright reference and marker."""
    s = a.series
    rows = max(s.nx, s.states.shape[1] if s.states.size else 0) + max(
        s.nu, s.commands.shape[1] if s.commands.size else 0)
    fig = _figure(10.0, 1.9 * max(rows, 1) + 0.6)
    if not s.states.size and not s.commands.size:
        return _no_data(fig, 'no states or commands recorded')
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    t_up = upright_time(a)
    row = 0
    for i in range(s.states.shape[1] if s.states.size else 0):
        ax = axes[row]
        ax.plot(s.state_t, s.states[:, i], lw=1.2, color='tab:blue')
        if i == s.angle_index:
            for k, level in enumerate(_upright_levels(s.states[:, i])):
                ax.axhline(level, color='tab:green', ls=':', lw=1.2,
                           label='upright' if k == 0 else None)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc='lower right', fontsize=8)
        name = s.state_names[i] if i < len(s.state_names) else f'x{i}'
        ax.set_ylabel(_label(name, s.state_units, i))
        row += 1
    for i in range(s.commands.shape[1] if s.commands.size else 0):
        ax = axes[row]
        u = s.commands[:, i]
        ax.step(s.command_t, u, where='post', lw=1.2, color='tab:red', label='command')
        if s.sigmas.size and s.sigmas.shape[1] > i and len(s.sigma_t) > 0:
            sig = np.interp(s.command_t, s.sigma_t, s.sigmas[:, i])
            ax.fill_between(s.command_t, u - 2 * sig, u + 2 * sig, step='post',
                            color='tab:red', alpha=0.2, lw=0, label='+-2 sigma')
        for n, lim in enumerate((s.u_min, s.u_max)):
            if lim is not None and i < len(lim) and np.isfinite(lim[i]):
                ax.axhline(lim[i], color='0.3', ls='--', lw=0.8,
                           label='input limit' if n == 0 else None)
        name = s.input_names[i] if i < len(s.input_names) else f'u{i}'
        ax.set_ylabel(_label(name, s.input_units, i))
        ax.legend(loc='upper right', fontsize=8, ncol=3)
        row += 1
    for ax in axes:
        ax.grid(alpha=0.3)
        if t_up is not None:
            ax.axvline(t_up, color='tab:green', lw=1.0, alpha=0.8)
    if t_up is not None:
        axes[0].annotate(f'upright from {a.summary["time_to_upright_s"]:.2f} s',
                         (t_up, 0.04), xycoords=('data', 'axes fraction'),
                         xytext=(5, 0), textcoords='offset points', color='tab:green',
                         fontsize=9, va='bottom')
    axes[-1].set_xlabel(TIME_LABEL)
    fig.suptitle('States and commands')
    fig.tight_layout()
    fig.align_ylabels(axes)
    return fig


def phase_portrait(a: Analysis) -> Figure:
    """The upright angle against its rate: the recorded run and a few plans (by time)."""
    s = a.series
    fig = _figure(7.0, 6.0)
    if not s.states.size or s.angle_index is None:
        return _no_data(fig, 'no states (or no angle) for a phase portrait')
    i = s.angle_index
    j = i + s.nx // 2
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(s.states[:, i], s.states[:, j], color='0.25', lw=2.6, label='recorded',
            zorder=1)
    ax.plot(s.states[0, i], s.states[0, j], 'o', color='k', label='start')
    if s.plans:
        cmap = matplotlib.colormaps['viridis']
        times = np.array([t for t, _ in s.plans])
        span = max(float(times.max() - times.min()), 1e-9)
        for n, (t, plan) in enumerate(s.plans):
            color = cmap(0.85 * (t - times.min()) / span)
            ax.plot(plan[:, i], plan[:, j], color=color, lw=1.3, ls='--', zorder=2,
                    label=f'plans at {", ".join(f"{v:.1f}" for v in times)} s '
                          '(dark to light)' if n == 0 else None)
    for k, level in enumerate(_upright_levels(s.states[:, i])):
        ax.plot(level, 0.0, '*', color='tab:green', ms=13, zorder=3,
                label='upright' if k == 0 else None)
    ax.set_xlabel(_label(s.state_names[i] if i < len(s.state_names) else 'angle',
                         s.state_units, i))
    ax.set_ylabel(_label(s.state_names[j] if j < len(s.state_names) else 'rate',
                         s.state_units, j))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='best')
    ax.set_title('Phase portrait')
    fig.tight_layout()
    return fig


def latency(a: Analysis) -> Figure:
    """Distribution of the round trip, with its and the command latency's percentiles."""
    s, summary = a.series, a.summary
    fig = _figure(8.0, 5.2)
    trips = s.round_trip_ms_sample[np.isfinite(s.round_trip_ms_sample)]
    if not trips.size:
        return _no_data(fig, 'no round trips (commands without recorded states)')
    ax = fig.add_subplot(1, 1, 1)
    low = max(float(trips.min()), 1e-3)
    high = max(float(trips.max()), low * 1.01)
    bins = list(np.geomspace(low, high, min(60, max(10, int(np.sqrt(trips.size))))))
    ax.hist(np.clip(trips, low, high), bins=bins, color='tab:cyan',
            label='round trip (simulator: state published -> command received)')
    ax.set_xscale('log')
    lines = ((names.ROUND_TRIP_MS_P50, 'round trip p50', 'k', '-'),
             (names.ROUND_TRIP_MS_P99, 'round trip p99', 'k', '--'),
             (names.COMMAND_LATENCY_MS_P50, 'command latency p50 (planner)', 'tab:red', '-'),
             (names.COMMAND_LATENCY_MS_P99, 'command latency p99 (planner)', 'tab:red', '--'))
    for key, label, color, ls in lines:
        v = summary.get(key)
        if v is not None and np.isfinite(v) and v > 0:
            ax.axvline(v, color=color, ls=ls, lw=1.2, label=f'{label} = {v:.2f} ms')
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.set_xlabel('latency [ms] (log scale)')
    ax.set_ylabel('commands')
    ax.set_title('Latencies over the whole run (command latency: planner, state received '
                 '-> command published)', fontsize=10)
    ax.legend(fontsize=8, loc='upper center', bbox_to_anchor=(0.5, -0.17), ncol=2)
    ax.grid(alpha=0.3, which='both', axis='x')
    fig.tight_layout()
    return fig


def solve_time_hist(a: Analysis) -> Figure:
    """The histogram of the planner's solve times."""
    s = a.series
    fig = _figure(7.0, 4.0)
    values = s.solve_ms_sample[np.isfinite(s.solve_ms_sample)]
    if not values.size:
        return _no_data(fig, 'no solve times in /diagnostics')
    ax = fig.add_subplot(1, 1, 1)
    ax.hist(values, bins=min(60, max(10, int(np.sqrt(values.size)))), color='tab:purple')
    for q, ls in ((50, '-'), (99, '--')):
        v = float(np.percentile(values, q))
        ax.axvline(v, color='k', ls=ls, lw=1, label=f'p{q} = {v:.2f} ms')
    ax.set_xlabel('solve time per replan [ms]')
    ax.set_ylabel('replans')
    ax.legend(fontsize=8)
    ax.set_title('Solve time')
    fig.tight_layout()
    return fig


def diagnostics(a: Analysis) -> Figure:
    """Solve time, alpha and the expert gate against time."""
    s = a.series
    fig = _figure(10.0, 5.5)
    if not s.diag_t.size:
        return _no_data(fig, f'no {PLANNER_STATUS} diagnostics')
    axes = fig.subplots(3, 1, sharex=True, gridspec_kw={'height_ratios': [3, 3, 1]})
    axes[0].plot(s.diag_t, s.solve_ms, '.', ms=3, color='tab:purple')
    axes[0].set_ylabel('solve time [ms]')
    alpha = s.alpha
    ok = np.isfinite(alpha) & (alpha > 0)
    axes[1].plot(s.diag_t[ok], alpha[ok], color='tab:orange')
    if ok.any():
        axes[1].set_yscale('log')
    axes[1].set_ylabel('alpha [1/cost]')
    gate = s.gate_inside
    good = np.isfinite(gate)
    axes[2].step(s.diag_t[good], gate[good], where='post', color='tab:green')
    axes[2].set_yticks([0, 1], ['outside', 'inside'])
    axes[2].set_ylim(-0.3, 1.3)
    axes[2].set_ylabel('expert gate')
    axes[2].set_xlabel(TIME_LABEL)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle('Planner diagnostics (one point per status)')
    fig.tight_layout()
    return fig


def cost_per_second(a: Analysis) -> Figure:
    """The closed-loop running cost summed per second of plant time.

    The last second is usually covered only in part: its bar is as wide as the part.
    """
    s = a.series
    fig = _figure(8.0, 4.0)
    if not s.cost_per_second:
        return _no_data(fig, 'no cost (no states, or unknown task)')
    ax = fig.add_subplot(1, 1, 1)
    t = np.array([b for b, _ in s.cost_per_second], dtype=float)
    c = np.array([v for _, v in s.cost_per_second], dtype=float)
    width = np.full(t.shape, 1.0)
    steps, dt = a.summary.get('cost_steps'), a.summary.get('dt_s')
    if steps and dt:
        end = steps * dt
        width[-1] = float(np.clip(end - t[-1], 0.02, 1.0))
    ax.bar(t, c, width=0.92 * width, align='edge', color='tab:blue')
    if width[-1] < 0.999:
        ax.annotate(f'{width[-1]:.2f} s', (t[-1] + width[-1] / 2, c[-1]), ha='center',
                    va='bottom', fontsize=8, xytext=(0, 2), textcoords='offset points')
    if (c > 0).all() and c.max() / max(c.min(), 1e-300) > 1e3:
        ax.set_yscale('log')
    ax.set_xlabel('plant time [s] (state stamps since the first state)')
    ax.set_ylabel('running cost in the second')
    ax.set_title('Closed-loop cost per second')
    ax.grid(alpha=0.3, axis='y')
    fig.tight_layout()
    return fig


BUILDERS: dict[str, Callable[[Analysis], Figure]] = {
    'states_commands': states_commands,
    'phase_portrait': phase_portrait,
    'latency': latency,
    'solve_time_hist': solve_time_hist,
    'diagnostics': diagnostics,
    'cost_per_second': cost_per_second,
}


def render(analysis: Analysis) -> dict[str, bytes]:
    """Render every figure of :data:`FIGURES` to PNG bytes."""
    return {name: _png(BUILDERS[name](analysis)) for name in FIGURES}


def write_plots(analysis: Analysis, directory: str | os.PathLike[str],
                pngs: dict[str, bytes] | None = None) -> list[Path]:
    """Write the figures as ``DIR/<name>.png`` (creating ``DIR``); returns the paths."""
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f'cannot create the plot directory {out}: {err.strerror}') from None
    pngs = render(analysis) if pngs is None else pngs
    paths = []
    for name, data in pngs.items():
        path = out / f'{name}.png'
        try:
            path.write_bytes(data)
        except OSError as err:
            raise ValueError(f'cannot write {path}: {err.strerror or err}') from None
        paths.append(path)
    return paths


__all__ = ['BUILDERS', 'FIGURES', 'render', 'write_plots']
