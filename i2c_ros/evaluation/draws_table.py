"""Table 1 over input-prior draws: every cell as the median over draws 0..N-1.

The tasks draw the mean of the initial input prior at random (method section 7) and
the task seed selects the draw (:mod:`i2c_ros.evaluation.prior_draws`). One draw's cell
carries that initialisation spread on top of the rollout noise, so each cell of
:func:`run_draws` is the protocol (method section 8: 100 rollouts, rollout seed 0, the
protocol noise) repeated for task seeds ``0..N-1``: the cell reports the median of each
percentile over the draws, its range (min-max), and draw 0's figures alongside. Every
(draw, task, optimisation) is one job of a local process pool.
"""
from __future__ import annotations

import csv
import dataclasses
import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from i2c_ros.evaluation import protocol
from i2c_ros.evaluation.protocol import PAPER, SPECS, ColumnResult, Settings, jobs, run_columns
from i2c_ros.evaluation.table1 import Progress, machine_info

STATS = ('p10', 'p50', 'p90')


@dataclass
class DrawsTable:
    """``results[draw][task][column]`` for draws ``0..N-1`` and how they were made."""

    results: dict[int, dict[str, dict[str, ColumnResult]]]
    settings: Settings
    seconds: float
    workers: int
    command: str = ''

    @property
    def draws(self) -> list[int]:
        """The task seeds (input-prior draws), in order."""
        return sorted(self.results)

    def cell(self, task: str, column: str) -> dict[str, dict[str, float]]:
        """``{stat: {median, min, max, draw0}}`` for p10, p50, p90 and success (x1e3)."""
        rows = [self.results[d][task][column] for d in self.draws
                if column in self.results[d].get(task, {})]
        out = {}
        for stat in STATS + ('success_rate',):
            vals = np.array([getattr(r, stat) for r in rows])
            out[stat] = {'median': float(np.median(vals)), 'min': float(vals.min()),
                         'max': float(vals.max()), 'draw0': float(vals[0])}
        return out

    def columns(self, task: str) -> list[str]:
        """Columns present for ``task`` in the paper's order."""
        first = self.results[self.draws[0]][task]
        return [c for c in protocol.ALL_COLUMNS if c in first]

    def summary(self) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
        """``{task: {column: cell}}`` (see :meth:`cell`)."""
        first = self.results[self.draws[0]]
        return {t: {c: self.cell(t, c) for c in self.columns(t)} for t in first}


def _job(task: str, columns: tuple[str, ...], settings: Settings) -> list[ColumnResult]:
    return run_columns(task, columns, settings)


def run_draws(task_names: list[str], columns: list[str], settings: Settings, draws: int,
              workers: int | None = None, progress: bool = True, command: str = '',
              address: str | None = None) -> DrawsTable:
    """The protocol for task seeds ``0..draws-1``; a local pool, or Ray at ``address``."""
    settings.validate()
    if draws < 1:
        raise ValueError(f'draws must be >= 1, got {draws}')
    items = [(d, task, cols) for d in range(draws) for task, cols in jobs(task_names, columns)]
    per_draw = {d: dataclasses.replace(settings, task_seed=d) for d in range(draws)}
    results: dict[int, dict[str, dict[str, ColumnResult]]] = {
        d: {t: {} for t in task_names} for d in range(draws)}
    bar = Progress(len(items)) if progress else None
    start = time.perf_counter()

    def collect(draw: int, done: list[ColumnResult]) -> None:
        for r in done:
            results[draw][r.task][r.column] = r
        if bar is not None:
            bar.update(f'draw {draw} {done[0].task}: {", ".join(r.column for r in done)}')

    if address is not None:
        from i2c_ros.evaluation.ray_pool import run_on_ray

        for draw, done in run_on_ray(address, _job, [(d, (t, c, per_draw[d]))
                                                     for d, t, c in items]):
            collect(draw, done)
        used = 0
    else:
        used = int(workers or os.cpu_count() or 1)
        if used == 1:
            for d, task, cols in items:
                collect(d, _job(task, cols, per_draw[d]))
        else:
            with ProcessPoolExecutor(max_workers=used) as pool:
                pending = {pool.submit(_job, t, c, per_draw[d]): d for d, t, c in items}
                while pending:
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        collect(pending.pop(fut), fut.result())
    return DrawsTable(results, settings, time.perf_counter() - start, used, command)


def _fmt(c: dict[str, float]) -> str:
    return f"{c['median']:.2f} [{c['min']:.2f}-{c['max']:.2f}]"


def markdown(table: DrawsTable) -> str:
    """``table1_draws.md``: median [min-max] over the draws and draw 0, per cell."""
    s, n = table.settings, len(table.draws)
    lines = ['# Table 1 over input-prior draws: p10, p90 (x1e3)', '',
             f'Each cell: the median over input-prior draws 0..{n - 1} (task seeds) of the '
             f'percentile of {s.rollouts} rollouts (rollout seed {s.seed}, the protocol '
             'noise), the range over the draws in brackets, then draw 0 alone and the '
             "paper's figure.", '',
             '| task | column | p10 median [range] | p90 median [range] | draw 0 p10, p90 | '
             'paper p10, p90 | success median | gate inside (draw 0) |',
             '|---|---|---|---|---|---|---|---|']
    for t, cols in table.summary().items():
        for c, cell in cols.items():
            paper = PAPER.get(t, {}).get(c)
            p = f'{paper[0]:.2f}, {paper[1]:.2f}' if paper else ''
            r0 = table.results[table.draws[0]][t][c]
            gate = '' if np.isnan(r0.gate_inside) else f'{100 * r0.gate_inside:.1f} %'
            lines.append(f"| {t} | {SPECS[c].label} | {_fmt(cell['p10'])} | "
                         f"{_fmt(cell['p90'])} | {cell['p10']['draw0']:.2f}, "
                         f"{cell['p90']['draw0']:.2f} | {p} | "
                         f"{100 * cell['success_rate']['median']:.0f} % | {gate} |")
    lines += convergence_lines(table)
    m = machine_info()
    lines += ['', f'- command: `{table.command or "(Python API)"}`',
              f'- wall time: {table.seconds:.1f} s with {table.workers or "Ray"} workers; '
              f"machine: nproc {m['nproc']}, {m['cpu']}; written {m['date_utc']}, "
              f"commit {m['commit']}",
              f'- i2c iterations: {s.iterations}; baseline options: '
              f"{s.baseline_options or 'defaults'}", '']
    return '\n'.join(lines)


def convergence_lines(table: DrawsTable) -> list[str]:
    """Per baseline cell: how many draws stopped by the solver's own test, and iterations."""
    lines = []
    for t, cols in table.summary().items():
        for c in cols:
            rows = [table.results[d][t][c] for d in table.draws if c in table.results[d][t]]
            flags = [r.info.get('converged') for r in rows]
            if SPECS[c].solver == 'i2c' or None in flags:
                continue
            its = [int(str(r.info['iterations'])) for r in rows]
            lines.append(f'- {t}, {SPECS[c].label}: converged on {sum(map(bool, flags))} of '
                         f'{len(rows)} draws, iterations median {int(np.median(its))} '
                         f'[{min(its)}-{max(its)}], optimisation median '
                         f'{np.median([r.opt_seconds for r in rows]):.1f} s')
    return [''] + lines if lines else []


def write(table: DrawsTable, out: Path) -> dict[str, Path]:
    """Write ``table1_draws.md`` and ``table1_draws.csv`` (one row per draw and cell)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {'md': out / 'table1_draws.md', 'csv': out / 'table1_draws.csv'}
    paths['md'].write_text(markdown(table))
    with paths['csv'].open('w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(['draw', 'task', 'column', 'p10', 'p50', 'p90', 'success_rate',
                    'gate_inside', 'noiseless_cost', 'iterations', 'converged',
                    'opt_seconds'])
        for d in table.draws:
            for t, cols in table.results[d].items():
                for c, r in cols.items():
                    w.writerow([d, t, c, round(r.p10, 4), round(r.p50, 4), round(r.p90, 4),
                                r.success_rate, round(r.gate_inside, 4),
                                round(r.noiseless_cost / 1e3, 4),
                                r.info.get('iterations', ''), r.info.get('converged', ''),
                                round(r.opt_seconds, 3)])
    return paths
