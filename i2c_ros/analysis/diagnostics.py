"""The planner's and the simulator's ``/diagnostics`` statuses of a bag, in one pass.

A status named :data:`~i2c_ros.wire.names.PLANNER_STATUS` (or ending in it) is one planner
report: its level is counted and its keys (:data:`~i2c_ros.wire.names.PLANNER_KEYS`) go into
running statistics, percentiles and a decimated series; missing or malformed values are
skipped. The last statuses of the planner, the simulator and the executor node (with
``executor_node``) are kept as they are.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from i2c_ros.analysis.recorded import parse_float, parse_int
from i2c_ros.analysis.result import Series
from i2c_ros.analysis.stats import Decimator, Reservoir, RunningStats
from i2c_ros.analysis.track import (
    Status,
    Track,
    is_executor_status,
    is_planner_status,
    is_simulator_status,
)
from i2c_ros.wire import names

LEVEL_NAMES = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}
"""``DiagnosticStatus.level`` values by name."""


class DiagnosticsTrack(Track):
    """Statistics of the planner statuses and the last status of each node."""

    def __init__(self, max_points: int = 4000, reservoir_size: int = 100_000) -> None:
        self.count = 0
        self.solve = Reservoir(reservoir_size)
        self._solve_stats = RunningStats()
        self._iterations = RunningStats()
        self._state_age = Reservoir(reservoir_size)
        self._alpha = RunningStats()
        self._alpha_last: float | None = None
        self._expected_cost_last: float | None = None
        self._gate = [0, 0]
        self._counters: dict[str, int] = {}
        self._levels: dict[str, int] = {}
        self.planner_task: str | None = None
        self.simulator: dict[str, str] | None = None
        self.planner: dict[str, str] | None = None
        self.executor: dict[str, str] | None = None
        self._series = Decimator(max_points)
        self._replans_first: tuple[float, int] | None = None
        self._replans_last: tuple[float, int] | None = None

    def on_statuses(self, t: float, statuses: Sequence[Status]) -> None:
        """Take the statuses of one ``DiagnosticArray`` logged ``t`` seconds into the bag."""
        for status in statuses:
            if is_simulator_status(status.name):
                self.simulator = status.values
            if is_executor_status(status.name):
                self.executor = status.values
            if is_planner_status(status.name):
                self._add_planner(t, status.level, status.values)

    def _add_planner(self, t: float, level: int, values: dict[str, str]) -> None:
        self.planner = values
        self.count += 1
        label = LEVEL_NAMES.get(level, str(level))
        self._levels[label] = self._levels.get(label, 0) + 1
        solve = parse_float(values.get(names.SOLVE_MS))
        if solve is not None:
            self.solve.add(solve)
            self._solve_stats.add(solve)
        iterations = parse_float(values.get(names.ITERATIONS))
        if iterations is not None:
            self._iterations.add(iterations)
        alpha = parse_float(values.get(names.ALPHA))
        if alpha is not None:
            self._alpha.add(alpha)
            self._alpha_last = alpha
        expected = parse_float(values.get(names.EXPECTED_COST))
        if expected is not None:
            self._expected_cost_last = expected
        gate_text = values.get(names.GATE_INSIDE, '').strip().lower()
        gate = {'true': 1.0, 'false': 0.0}.get(gate_text, math.nan)
        if not math.isnan(gate):
            self._gate[0] += int(gate)
            self._gate[1] += 1
        for key in names.PLANNER_COUNTERS:
            v = parse_int(values.get(key))
            if v is not None:
                self._counters[key] = v
        replans = parse_int(values.get(names.REPLANS))
        if replans is not None:
            self._replans_last = (t, replans)
            if self._replans_first is None:
                self._replans_first = (t, replans)
        age = parse_float(values.get(names.STATE_AGE_MS))
        if age is not None:
            self._state_age.add(age)
        task_name = values.get(names.TASK)
        if task_name:
            self.planner_task = task_name
        if self._series.offer():
            self._series.keep((t, math.nan if solve is None else solve,
                               math.nan if alpha is None else alpha, gate))

    def summary(self) -> dict[str, Any]:
        """Return the diagnostics part of the analysis summary (keys in report order)."""
        solve = self.solve_time()
        return {
            'diagnostics_count': self.count,
            'solve_ms_p50': solve[names.SOLVE_MS_P50],
            'solve_ms_p99': solve[names.SOLVE_MS_P99],
            'solve_ms_mean': self._solve_stats.scalar('mean'),
            'solve_ms_max': solve[names.SOLVE_MS_MAX],
            'iterations_mean': self._iterations.scalar('mean'),
            'alpha_last': self._alpha_last,
            'alpha_min': self._alpha.scalar('min'),
            'alpha_max': self._alpha.scalar('max'),
            'expected_cost_last': self._expected_cost_last,
            'gate_inside_fraction': self._gate[0] / self._gate[1] if self._gate[1] else None,
            'replans': self._counters.get(names.REPLANS),
            'replan_hz': self.replan_rate(),
            'overruns': self._counters.get(names.OVERRUNS),
            'rejected_states': self._counters.get(names.REJECTED_STATES),
            **self.command_latency(),
            'state_age_ms_p50': self._state_age.percentile(50),
            'state_age_ms_p99': self._state_age.percentile(99),
            'diagnostics_levels': dict(sorted(self._levels.items())),
            'planner_task': self.planner_task,
            'simulator_status': self.simulator,
            'planner_status': self.planner,
            'executor_status': self.executor,
        }

    def command_latency(self) -> dict[str, float | None]:
        """The planner's command latency over the run: from its last status."""
        last = self.planner or {}
        return {key: parse_float(last.get(key)) for key in (
            names.COMMAND_LATENCY_MS_P50, names.COMMAND_LATENCY_MS_P99,
            names.COMMAND_LATENCY_MS_MAX)}

    def solve_time(self) -> dict[str, float | None]:
        """Solve time p50, p99 and max over every replan of the run.

        The planner's own percentiles from its last status; else (a status without them)
        those of the statuses' ``solve_ms``, which are a sample of the replans (the planner
        sends its status about once a second, not once per replan).
        """
        last = self.planner or {}
        own = {key: parse_float(last.get(key)) for key in (
            names.SOLVE_MS_P50, names.SOLVE_MS_P99, names.SOLVE_MS_MAX)}
        if own[names.SOLVE_MS_P50] is not None:
            return own
        return {names.SOLVE_MS_P50: self.solve.percentile(50),
                names.SOLVE_MS_P99: self.solve.percentile(99),
                names.SOLVE_MS_MAX: self._solve_stats.scalar('max')}

    def replan_rate(self) -> float | None:
        """Replans per second over the whole run.

        The planner's ``replans`` counter from its first to its last status: not the
        decimated series, nor the rate of statuses.
        """
        if self._replans_first is None or self._replans_last is None:
            return None
        (t0, n0), (t1, n1) = self._replans_first, self._replans_last
        return (n1 - n0) / (t1 - t0) if t1 > t0 and n1 > n0 else None

    def fill(self, series: Series) -> None:
        """Put the decimated solve time, alpha and gate series into ``series``."""
        if self._series.items:
            d = np.array(self._series.items, dtype=float)
            series.diag_t, series.solve_ms = d[:, 0], d[:, 1]
            series.alpha, series.gate_inside = d[:, 2], d[:, 3]
        series.solve_ms_sample = self.solve.values()


__all__ = ['LEVEL_NAMES', 'DiagnosticsTrack', 'is_planner_status', 'is_simulator_status']
