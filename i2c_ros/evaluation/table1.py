"""The paper's Table 1 on every core: all columns on both tasks, files and target checks.

Runs the protocol of :mod:`i2c_ros.evaluation.protocol` (method section 8) for every
``(task, optimisation)`` in a :class:`concurrent.futures.ProcessPoolExecutor` with
``os.cpu_count()`` workers, most expensive first, with a progress bar on stderr, and
writes

- ``table1.md``: the paper's layout (rows = tasks, columns = the nine controllers and the
  extra ``i2c_CE_E_linear``), each cell ``ours p10, p90 (paper p10, p90)`` in units of
  1e3, then medians, success rates, optimisation times, the targets of method section 8 checked
  against the numbers, the command and the machine;
- ``table1.csv``: long format, one row per (task, column);
- ``table1.png``: the cost distribution of every controller (box: quartiles, whiskers:
  10th-90th percentile, the paper's 10th/90th as red ticks).
"""
from __future__ import annotations

import csv
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from i2c_ros.evaluation import protocol
from i2c_ros.evaluation.machine import describe, load_text
from i2c_ros.evaluation.protocol import (
    COLUMNS,
    PAPER,
    SPECS,
    ColumnResult,
    Settings,
    jobs,
    run_columns,
)

OPEN_LOOP = ('i2c_S_FF', 'i2c_CE_FF', 'tpfc')
"""The open-loop-optimised columns (FF), for the target on the 10th percentile."""
TARGET_P90 = {'pendulum': 17.11, 'cartpole': 83.87}
"""The paper's (CE, E) 90th percentiles, the bound on ours (method section 8)."""


@dataclass
class Table:
    """All results: ``results[task][column]`` plus how and where they were made."""

    results: dict[str, dict[str, ColumnResult]]
    settings: Settings
    seconds: float
    workers: int
    command: str = ''
    machine: dict[str, str] = field(default_factory=dict)

    @property
    def tasks(self) -> list[str]:
        """Task names in run order."""
        return list(self.results)

    def columns(self, task: str) -> list[str]:
        """Columns present for ``task`` in the paper's order (extras last)."""
        return [c for c in protocol.ALL_COLUMNS if c in self.results[task]]

    def summary(self) -> dict[str, dict[str, dict[str, float]]]:
        """``{task: {column: {p10, p50, p90, success_rate}}}`` for the nine paper columns."""
        return {t: {c: r.summary() for c, r in self.results[t].items() if c in COLUMNS}
                for t in self.results}


def machine_info() -> dict[str, str]:
    """``nproc``, CPU, load, Python, platform, date and commit (:mod:`.machine`)."""
    info = describe()
    return {'nproc': str(info['cores']), 'cpu': str(info['cpu']),
            'load_average': load_text(), 'python': str(info['python']),
            'platform': str(info['platform']), 'date_utc': str(info['date_utc']),
            'commit': str(info['commit'] or 'unknown')}


class Progress:
    """A dependency-free progress bar on a text stream (stderr by default)."""

    def __init__(self, total: int, stream=None, width: int = 30) -> None:
        self.total = max(int(total), 1)
        self.done = 0
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.start = time.perf_counter()
        self.tty = bool(getattr(self.stream, 'isatty', lambda: False)())

    def update(self, what: str) -> None:
        """Count one finished item and redraw."""
        self.done += 1
        filled = int(self.width * self.done / self.total)
        bar = '#' * filled + '.' * (self.width - filled)
        line = (f'[{bar}] {self.done}/{self.total} {time.perf_counter() - self.start:6.1f} s'
                f'  {what}')
        end = '' if self.tty and self.done < self.total else '\n'
        self.stream.write(('\r' if self.tty else '') + line.ljust(78) + end)
        self.stream.flush()


def _job(task: str, columns: tuple[str, ...], settings: Settings) -> list[ColumnResult]:
    return run_columns(task, columns, settings)


def run_table(task_names: list[str] | tuple[str, ...] = protocol.TASKS,
              columns: list[str] | tuple[str, ...] = protocol.ALL_COLUMNS,
              settings: Settings | None = None, workers: int | None = None,
              progress: bool = True, command: str = '',
              on_result: Callable[[ColumnResult], None] | None = None) -> Table:
    """Run the protocol for every task and column, in parallel over processes.

    ``workers`` defaults to ``os.cpu_count()``; ``workers=1`` runs in this process (no
    pool). ``on_result`` is called for every finished column.
    """
    settings = settings or Settings()
    settings.validate()
    items = jobs(list(task_names), list(columns))
    workers = int(workers or os.cpu_count() or 1)
    bar = Progress(len(items)) if progress else None
    results: dict[str, dict[str, ColumnResult]] = {t: {} for t in task_names}
    machine = machine_info()
    start = time.perf_counter()

    def collect(done: list[ColumnResult]) -> None:
        for r in done:
            results[r.task][r.column] = r
            if on_result is not None:
                on_result(r)
        if bar is not None:
            bar.update(f'{done[0].task}: {", ".join(r.column for r in done)}')

    if workers == 1:
        for task, cols in items:
            collect(_job(task, cols, settings))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            pending = {pool.submit(_job, task, cols, settings) for task, cols in items}
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    collect(fut.result())
    seconds = time.perf_counter() - start
    machine['load_average_end'] = machine_info()['load_average']
    ordered = {t: {c: results[t][c] for c in protocol.ALL_COLUMNS if c in results[t]}
               for t in task_names}
    return Table(ordered, settings, seconds, workers, command, machine)


def _cell(r: ColumnResult) -> str:
    paper = r.paper
    ours = f'{r.p10:.2f}, {r.p90:.2f}'
    return f'{ours} (paper {paper[0]:.2f}, {paper[1]:.2f})' if paper else ours


def check_targets(table: Table) -> list[tuple[str, bool | None, str]]:
    """The targets of method section 8 for i2c (CE, E), each ``(claim, holds, numbers)``.

    Checked for the (CE, E) column as specified (expert execution) and, when present,
    for the same solution executed with the linear controller (``i2c_CE_E_linear``),
    always against the nine paper columns.
    """
    out: list[tuple[str, bool | None, str]] = []
    for task in table.tasks:
        res = table.results[task]
        paper_cols = [c for c in COLUMNS if c in res]
        for name in ('i2c_CE_E', 'i2c_CE_E_linear'):
            ce = res.get(name)
            if ce is None:
                continue
            who = f'{task}, {name}'
            others = [c for c in paper_cols if c != 'i2c_CE_E']
            if others:
                best = min(others, key=lambda c: res[c].p90)
                out.append((f'{who}: lowest 90th percentile of the nine columns',
                            ce.p90 < res[best].p90,
                            f'{ce.p90:.2f} vs the lowest other, {best} {res[best].p90:.2f}'))
            ff = [c for c in OPEN_LOOP if c in res]
            if ff:
                best_ff = min(ff, key=lambda c: res[c].p10)
                ratio = ce.p10 / res[best_ff].p10
                out.append((f'{who}: 10th percentile within 5 % of the best open-loop column',
                            ratio <= 1.05,
                            f'{ce.p10:.2f} vs {best_ff} {res[best_ff].p10:.2f} '
                            f'({100 * (ratio - 1):+.1f} %)'))
            if 'i2c_CE_FF' in res:
                s_e, s_ff = ce.p90 - ce.p10, res['i2c_CE_FF'].p90 - res['i2c_CE_FF'].p10
                out.append((f'{who}: p90-p10 spread below that of (CE, FF)', s_e < s_ff,
                            f'{s_e:.2f} vs {s_ff:.2f}'))
            if task in TARGET_P90:
                out.append((f'{who}: p90 <= {TARGET_P90[task]:.2f}e3 (the paper\'s)',
                            ce.p90 <= TARGET_P90[task], f'{ce.p90:.2f}'))
    return out


def markdown(table: Table) -> str:
    """``table1.md``: the paper's layout with the paper's numbers beside ours."""
    s = table.settings
    cols = [c for c in protocol.ALL_COLUMNS if any(c in table.results[t] for t in table.tasks)]
    lines = ['# Table 1: 10th, 90th cost percentiles (x1e3)', '']
    if s.quick:
        lines += ['**Quick run** (shortened horizons, few iterations): checks the '
                  'plumbing; the numbers are not comparable with the paper.', '']
    lines += [f'{s.rollouts} rollouts per controller on the stochastic plant, rollout seed '
              f'{s.seed} for every column (the same noise), task seed {s.task_seed}, '
              'fixed x0; cells: ours `p10, p90` (paper `p10, p90`). Columns: '
              + ', '.join(f'`{c}` = {SPECS[c].label}' for c in cols) + '.', '',
              '| task | ' + ' | '.join(cols) + ' |', '|---' * (len(cols) + 1) + '|']
    for t in table.tasks:
        row = [_cell(table.results[t][c]) if c in table.results[t] else '' for c in cols]
        lines.append(f'| {t} | ' + ' | '.join(row) + ' |')
    lines += ['', '## Medians, success, optimisation', '',
              '| task | column | p10 | p50 | p90 | success | noiseless J | gate inside | '
              'optimisation s |', '|---|---|---|---|---|---|---|---|---|']
    for t in table.tasks:
        for c, r in table.results[t].items():
            gate = '' if np.isnan(r.gate_inside) else f'{100 * r.gate_inside:.0f} %'
            lines.append(f'| {t} | {c} | {r.p10:.2f} | {r.p50:.2f} | {r.p90:.2f} | '
                         f'{100 * r.success_rate:.0f} % | {r.noiseless_cost / 1e3:.2f} | '
                         f'{gate} | {r.opt_seconds:.2f} |')
    lines += ['', 'success: `cos(theta_H) > 0.95`; noiseless J: the executed policy without '
              'plant noise; gate inside: share of rollout steps where the expert gate '
              'applied the feedback law. Deterministic optimum of J under the input limits '
              '(method section 9): '
              + ', '.join(f'{t} {protocol.FLOOR[t]:.2f}' for t in table.tasks
                          if t in protocol.FLOOR) + '.',
              '', '## Targets (i2c CE, E)', '']
    if s.quick:
        lines.append('- not checked: a quick run is not the protocol')
    else:
        for claim, holds, numbers in check_targets(table):
            mark = 'n/a' if holds is None else ('holds' if holds else '**does not hold**')
            lines.append(f'- {claim}: {mark} ({numbers})')
    m = table.machine
    lines += ['', '## Run', '', f'- command: `{table.command or "(Python API)"}`',
              f'- wall time: {table.seconds:.1f} s with {table.workers} worker processes',
              f"- machine: nproc {m.get('nproc')}, {m.get('cpu')}, load average "
              f"{m.get('load_average')} at start, {m.get('load_average_end')} at the end",
              f"- Python {m.get('python')} on {m.get('platform')}",
              f"- started {m.get('date_utc')}, commit {m.get('commit')}",
              f'- i2c iterations: {s.iterations}; horizons: '
              f"{s.horizon or 'the tasks defaults'}; baseline options: "
              f"{s.baseline_options or 'defaults'}", '']
    return '\n'.join(lines)


CSV_FIELDS = ('task', 'column', 'label', 'solver', 'setting', 'mode', 'execute', 'p10', 'p50',
              'p90', 'mean', 'success_rate', 'paper_p10', 'paper_p90', 'noiseless_cost',
              'gate_inside', 'opt_seconds', 'rollouts', 'seed', 'iterations', 'converged')


def csv_rows(table: Table) -> list[dict[str, object]]:
    """One dictionary per (task, column) in :data:`CSV_FIELDS` (costs x1e3)."""
    rows = []
    for t in table.tasks:
        for c, r in table.results[t].items():
            spec = SPECS[c]
            paper = r.paper or (float('nan'), float('nan'))
            rows.append({
                'task': t, 'column': c, 'label': spec.label, 'solver': spec.solver,
                'setting': spec.setting, 'mode': spec.mode or '', 'execute': spec.execute,
                'p10': round(r.p10, 4), 'p50': round(r.p50, 4), 'p90': round(r.p90, 4),
                'mean': round(float(np.mean(r.costs)) / 1e3, 4),
                'success_rate': r.success_rate, 'paper_p10': paper[0], 'paper_p90': paper[1],
                'noiseless_cost': round(r.noiseless_cost / 1e3, 4),
                'gate_inside': round(r.gate_inside, 4), 'opt_seconds': round(r.opt_seconds, 3),
                'rollouts': len(r.costs), 'seed': table.settings.seed,
                'iterations': r.info.get('iterations', ''),
                'converged': r.info.get('converged', '')})
    return rows


def plot(table: Table, path: Path) -> None:
    """Cost distributions per controller and task (PNG, matplotlib Agg)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(table.tasks), 1, figsize=(12, 3.6 * len(table.tasks)),
                             squeeze=False)
    for ax, t in zip(axes[:, 0], table.tasks):
        cols = table.columns(t)
        data = [table.results[t][c].costs / 1e3 for c in cols]
        ax.boxplot(data, whis=(10, 90), showfliers=True, widths=0.6,
                   flierprops={'markersize': 3, 'alpha': 0.5})
        for i, c in enumerate(cols, start=1):
            paper = PAPER.get(t, {}).get(c)
            if paper:
                ax.plot([i + 0.36] * 2, paper, color='tab:red', marker='_', markersize=14,
                        linewidth=1.5, label='paper p10-p90' if i == 1 else None)
        if t in protocol.FLOOR:
            ax.axhline(protocol.FLOOR[t], color='0.4', linestyle=':', linewidth=1,
                       label='deterministic optimum')
        ax.set_xticks(range(1, len(cols) + 1))
        ax.set_xticklabels([SPECS[c].label.replace(', linear execution', '\nlinear exec.')
                            for c in cols], fontsize=8)
        ax.set_ylabel('cost J (x1e3)')
        quick = 'QUICK RUN, not the protocol - ' if table.settings.quick else ''
        ax.set_title(f'{quick}{t}: {table.settings.rollouts} rollouts per controller '
                     '(box: quartiles, whiskers: p10-p90)')
        ax.grid(axis='y', alpha=0.3)
        lo = min(min(float(np.percentile(d, 1)) for d in data),
                 min((PAPER.get(t, {}).get(c, (np.inf,))[0] for c in cols), default=np.inf),
                 protocol.FLOOR.get(t, np.inf))
        hi = max(max(float(np.percentile(d, 99)) for d in data),
                 max((PAPER.get(t, {}).get(c, (-np.inf, -np.inf))[1] for c in cols),
                     default=-np.inf))
        pad = 0.05 * (hi - lo) if hi > lo else 1.0
        ax.set_ylim(lo - pad, hi + pad)
        ax.legend(loc='upper left', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write(table: Table, out: Path) -> dict[str, Path]:
    """Write ``table1.md``, ``table1.csv`` and ``table1.png`` into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {'md': out / 'table1.md', 'csv': out / 'table1.csv', 'png': out / 'table1.png'}
    paths['md'].write_text(markdown(table))
    with paths['csv'].open('w', newline='') as fh:
        writer = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
        writer.writeheader()
        writer.writerows(csv_rows(table))
    plot(table, paths['png'])
    return paths
