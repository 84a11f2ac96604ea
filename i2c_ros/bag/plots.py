"""Figures of an :class:`~i2c_ros.bag.analysis.Analysis` as PNG bytes (matplotlib, Agg).

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas directly (no
``pyplot``, no global state, safe without a display). A figure whose data is absent says
so in its middle rather than being left out, so the set of files is always the same.
"""
from __future__ import annotations

import io
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from i2c_ros.bag.analysis import Analysis, Series
from i2c_ros.names import PLANNER_STATUS

FIGURES = ('states_commands', 'phase_portrait', 'solve_time_hist', 'diagnostics',
           'cost_per_second')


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


def states_commands(s: Series) -> Figure:
    """Plot every state component and every command against time, commands with +-2 sigma."""
    rows = max(s.nx, s.states.shape[1] if s.states.size else 0) + max(
        s.nu, s.commands.shape[1] if s.commands.size else 0)
    fig = _figure(10.0, 1.9 * max(rows, 1) + 0.6)
    if not s.states.size and not s.commands.size:
        return _no_data(fig, 'no states or commands recorded')
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    row = 0
    if s.states.size:
        for i in range(s.states.shape[1]):
            ax = axes[row]
            ax.plot(s.state_t, s.states[:, i], lw=1.2, color='tab:blue')
            name = s.state_names[i] if i < len(s.state_names) else f'x{i}'
            ax.set_ylabel(name)
            ax.grid(alpha=0.3)
            row += 1
    if s.commands.size:
        for i in range(s.commands.shape[1]):
            ax = axes[row]
            u = s.commands[:, i]
            ax.step(s.command_t, u, where='post', lw=1.2, color='tab:red', label='command')
            if s.sigmas.size and s.sigmas.shape[1] > i and len(s.sigma_t) > 0:
                sig = np.interp(s.command_t, s.sigma_t, s.sigmas[:, i])
                ax.fill_between(s.command_t, u - 2 * sig, u + 2 * sig, step='post',
                                color='tab:red', alpha=0.2, lw=0, label='+-2 sigma')
            for lim in (s.u_min, s.u_max):
                if lim is not None and i < len(lim) and np.isfinite(lim[i]):
                    ax.axhline(lim[i], color='0.3', ls='--', lw=0.8)
            name = s.input_names[i] if i < len(s.input_names) else f'u{i}'
            ax.set_ylabel(name)
            ax.grid(alpha=0.3)
            ax.legend(loc='upper right', fontsize=8)
            row += 1
    axes[-1].set_xlabel('time since the first message [s]')
    fig.suptitle('States and commands')
    fig.tight_layout()
    return fig


def phase_portrait(s: Series) -> Figure:
    """Plot the upright angle against its rate: the recorded run and a few plans."""
    fig = _figure(7.0, 6.0)
    if not s.states.size or s.angle_index is None:
        return _no_data(fig, 'no states (or no angle) for a phase portrait')
    i = s.angle_index
    j = i + s.nx // 2
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(s.states[:, i], s.states[:, j], color='0.25', lw=2.6, label='recorded',
            zorder=1)
    ax.plot(s.states[0, i], s.states[0, j], 'o', color='k')
    if s.plans:
        colors = [f'C{n % 10}' for n in range(len(s.plans))]
        for (t, plan), color in zip(s.plans, colors, strict=True):
            ax.plot(plan[:, i], plan[:, j], color=color, lw=1.2, ls='--',
                    label=f'plan at {t:.1f} s', zorder=2)
            ax.plot(plan[0, i], plan[0, j], '.', color=color)
    lo, hi = np.nanmin(s.states[:, i]), np.nanmax(s.states[:, i])
    for k in range(int(round(lo / (2 * np.pi))), int(round(hi / (2 * np.pi))) + 1):
        ax.plot(2 * np.pi * k, 0.0, '*', color='tab:green', ms=12)
    names = s.state_names
    ax.set_xlabel(names[i] if i < len(names) else 'angle')
    ax.set_ylabel(names[j] if j < len(names) else 'rate')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='best')
    ax.set_title('Phase portrait (star: upright)')
    fig.tight_layout()
    return fig


def solve_time_hist(s: Series) -> Figure:
    """Plot the histogram of the planner's solve times."""
    fig = _figure(7.0, 4.0)
    values = s.solve_ms_sample[np.isfinite(s.solve_ms_sample)]
    if not values.size:
        return _no_data(fig, 'no solve times in /diagnostics')
    ax = fig.add_subplot(1, 1, 1)
    ax.hist(values, bins=min(60, max(10, int(np.sqrt(values.size)))), color='tab:purple')
    for q, ls in ((50, '-'), (99, '--')):
        v = float(np.percentile(values, q))
        ax.axvline(v, color='k', ls=ls, lw=1, label=f'p{q} = {v:.2f} ms')
    ax.set_xlabel('solve time [ms]')
    ax.set_ylabel('count')
    ax.legend(fontsize=8)
    ax.set_title('Solve time')
    fig.tight_layout()
    return fig


def diagnostics(s: Series) -> Figure:
    """Plot solve time, alpha and the expert gate against time."""
    fig = _figure(10.0, 6.5)
    if not s.diag_t.size:
        return _no_data(fig, f'no {PLANNER_STATUS} diagnostics')
    axes = fig.subplots(3, 1, sharex=True)
    axes[0].plot(s.diag_t, s.solve_ms, '.', ms=3, color='tab:purple')
    axes[0].set_ylabel('solve [ms]')
    alpha = s.alpha
    ok = np.isfinite(alpha) & (alpha > 0)
    axes[1].plot(s.diag_t[ok], alpha[ok], color='tab:orange')
    if ok.any():
        axes[1].set_yscale('log')
    axes[1].set_ylabel('alpha')
    gate = s.gate_inside
    good = np.isfinite(gate)
    axes[2].step(s.diag_t[good], gate[good], where='post', color='tab:green')
    axes[2].set_yticks([0, 1], ['outside', 'inside'])
    axes[2].set_ylabel('gate')
    axes[2].set_xlabel('time since the first message [s]')
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle('Planner diagnostics')
    fig.tight_layout()
    return fig


def cost_per_second(s: Series) -> Figure:
    """Plot the closed-loop running cost summed per second of the run."""
    fig = _figure(8.0, 4.0)
    if not s.cost_per_second:
        return _no_data(fig, 'no cost (no states, or unknown task)')
    ax = fig.add_subplot(1, 1, 1)
    t = np.array([b for b, _ in s.cost_per_second], dtype=float)
    c = np.array([v for _, v in s.cost_per_second], dtype=float)
    ax.bar(t + 0.5, c, width=0.9, color='tab:blue')
    if (c > 0).all() and c.max() / max(c.min(), 1e-300) > 1e3:
        ax.set_yscale('log')
    ax.set_xlabel('second of the run (state stamps)')
    ax.set_ylabel('running cost')
    ax.set_title('Closed-loop cost per second')
    ax.grid(alpha=0.3, axis='y')
    fig.tight_layout()
    return fig


BUILDERS: dict[str, Callable[[Series], Figure]] = {
    'states_commands': states_commands,
    'phase_portrait': phase_portrait,
    'solve_time_hist': solve_time_hist,
    'diagnostics': diagnostics,
    'cost_per_second': cost_per_second,
}


def render(analysis: Analysis) -> dict[str, bytes]:
    """Render every figure of :data:`FIGURES` to PNG bytes."""
    return {name: _png(BUILDERS[name](analysis.series)) for name in FIGURES}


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
