"""The evaluation protocol of the paper's Table 1 (method section 8).

Per task and column: optimise the controller, then run ``rollouts`` (100) rollouts of the
resulting policy on the stochastic plant from the fixed ``x0`` with the protocol's plant
noise (pendulum ``1e-3 I``, cartpole ``1e-6 I``: the tasks' default process noise), all
columns with the **same recorded seed** so that they face the same noise sequences, score
each rollout with ``J`` (method section 1) and report the 10th / 50th / 90th percentile
(in units of 1e3, like the paper) and the success rate ``cos(theta_H) > 0.95``.

Columns (method section 8 and the paper's Table 1):

- ``i2c_S_E``, ``i2c_CE_E``: i2c optimised in expert mode, executed with the expert
  (chi-squared gated) controller ``policy.gated(True)`` (method section 4);
- ``i2c_S_FF``, ``i2c_S_FB``, ``i2c_CE_FF``, ``i2c_CE_FB``: open-loop / feedback mode,
  executed with the time-varying linear controller ``u = k_t + K_t x``;
- ``tpfc`` (CE, FF), ``ilqr`` (CE, FB), ``gps`` (S, FB): the baselines of
  :mod:`i2c_ros.baselines` with their documented defaults, executed with their policies.
  Every iterative baseline runs under one rule: its own stopping test, an iteration cap
  it does not reach on the protocol's draws and its documented step size or step
  adaptation (T-PFC: IPOPT's test, cap 1000; iLQR: relative improvement below ``1e-7``,
  line search, cap 5000; GPS: relative change of ``E[J]`` below ``1e-4``, the KL step
  adapted by predicted against actual improvement, cap 1000), so
  ``BASELINE_OPTIONS`` is empty and ``i2c-ros table1`` runs each until its stopping test
  ends it (for GPS a stall at its smallest step, docs/results/gps.md).

S plans with the plant's process noise, CE without. i2c uses cubature, 200 EM iterations
on the pendulum and 100 on the cartpole, and the solver's defaults otherwise (adaptive
alpha, damping 0.95, soft expert weight during optimisation, ``p = 0.95``).

The extra column ``i2c_CE_E_linear`` executes the *same* (CE, E) solution with the plain
time-varying linear controller: under certainty equivalence the posterior state
covariance is far narrower than the plant noise, so the expert gate is mostly "outside"
and falls back to open loop; the extra column shows what the gate costs.

Nothing here is tuned to the results: noise, ``x0``, seeds and iteration counts are the
docs/method.md's.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from i2c_ros import tasks as task_library
from i2c_ros.evaluation.rollouts import rollout
from i2c_ros.solver.policy import Policy
from i2c_ros.tasks import Task

if TYPE_CHECKING:
    from i2c_ros.baselines.lqr import BaselineResult

TASKS = ('pendulum', 'cartpole')
COLUMNS = ('i2c_S_E', 'i2c_CE_E', 'i2c_S_FF', 'i2c_S_FB', 'i2c_CE_FF', 'i2c_CE_FB',
           'tpfc', 'ilqr', 'gps')
EXTRA_COLUMNS = ('i2c_CE_E_linear',)
ALL_COLUMNS = COLUMNS + EXTRA_COLUMNS

ITERATIONS = {'pendulum': 200, 'cartpole': 100}
ROLLOUTS = 100
ROLLOUT_SEED = 0
TASK_SEED = 0
SUCCESS_COS = 0.95
GATE_P = 0.95

PAPER: dict[str, dict[str, tuple[float, float]]] = {
    'pendulum': {
        'i2c_S_E': (13.46, 21.53), 'i2c_CE_E': (12.81, 17.11), 'i2c_S_FF': (17.72, 21.94),
        'i2c_S_FB': (19.23, 21.43), 'i2c_CE_FF': (13.97, 26.77), 'i2c_CE_FB': (19.49, 22.31),
        'tpfc': (18.10, 26.31), 'ilqr': (23.33, 26.46), 'gps': (19.45, 20.91)},
    'cartpole': {
        'i2c_S_E': (85.06, 87.43), 'i2c_CE_E': (81.83, 83.87), 'i2c_S_FF': (89.53, 94.67),
        'i2c_S_FB': (93.53, 95.71), 'i2c_CE_FF': (86.93, 89.75),
        'i2c_CE_FB': (121.89, 123.88), 'tpfc': (111.31, 118.57), 'ilqr': (142.23, 145.78),
        'gps': (120.80, 122.45)},
}
"""The paper's Table 1: (10th, 90th) cost percentiles in units of 1e3."""

BASELINE_OPTIONS: dict[str, dict[str, object]] = {}
"""Protocol options per baseline: none, every baseline runs with its own defaults (the
rule above, written in each baseline's docstring)."""

FLOOR = {'pendulum': 12.59, 'cartpole': 76.08}
"""Deterministic optimum of ``J`` under the input limits, x1e3 (method section 9)."""


@dataclass(frozen=True)
class Column:
    """One column of Table 1: which solver, setting and mode optimise, how it executes.

    ``execute`` is ``expert`` (the chi-squared gated expert controller), ``linear`` (the
    time-varying linear-Gaussian controller's mean) or ``baseline`` (the baseline's own
    policy). Columns with the same :attr:`solve_key` share one optimisation.
    """

    name: str
    label: str
    solver: str
    setting: str
    mode: str | None
    execute: str

    @property
    def solve_key(self) -> tuple[str, str, str | None]:
        """What is optimised: ``(solver, setting, mode)``."""
        return self.solver, self.setting, self.mode


SPECS: dict[str, Column] = {c.name: c for c in (
    Column('i2c_S_E', 'i2c (S, E)', 'i2c', 'S', 'expert', 'expert'),
    Column('i2c_CE_E', 'i2c (CE, E)', 'i2c', 'CE', 'expert', 'expert'),
    Column('i2c_S_FF', 'i2c (S, FF)', 'i2c', 'S', 'open_loop', 'linear'),
    Column('i2c_S_FB', 'i2c (S, FB)', 'i2c', 'S', 'feedback', 'linear'),
    Column('i2c_CE_FF', 'i2c (CE, FF)', 'i2c', 'CE', 'open_loop', 'linear'),
    Column('i2c_CE_FB', 'i2c (CE, FB)', 'i2c', 'CE', 'feedback', 'linear'),
    Column('tpfc', 'T-PFC (CE, FF)', 'tpfc', 'CE', None, 'baseline'),
    Column('ilqr', 'iLQR (CE, FB)', 'ilqr', 'CE', None, 'baseline'),
    Column('gps', 'GPS (S, FB)', 'gps', 'S', None, 'baseline'),
    Column('i2c_CE_E_linear', 'i2c (CE, E), linear execution', 'i2c', 'CE', 'expert',
           'linear'),
)}


@dataclass(frozen=True)
class Settings:
    """Protocol settings; :meth:`quick` is a smoke-test variant (short horizons).

    ``iterations`` (i2c EM iterations), ``horizon`` (``None``: the task's own) and
    ``baseline_options`` (keyword arguments per baseline) are per task name.
    """

    rollouts: int = ROLLOUTS
    seed: int = ROLLOUT_SEED
    task_seed: int = TASK_SEED
    iterations: dict[str, int] = field(default_factory=lambda: dict(ITERATIONS))
    horizon: dict[str, int | None] = field(default_factory=dict)
    baseline_options: dict[str, dict[str, object]] = field(
        default_factory=lambda: {k: dict(v) for k, v in BASELINE_OPTIONS.items()})
    quick: bool = False

    @classmethod
    def quick_settings(cls, rollouts: int = 10, seed: int = ROLLOUT_SEED) -> Settings:
        """Short horizons, few iterations and rollouts: checks the plumbing, not the paper."""
        return cls(rollouts=rollouts, seed=seed, iterations={'pendulum': 8, 'cartpole': 4},
                   horizon={'pendulum': 30, 'cartpole': 40},
                   baseline_options={'ilqr': {'max_iter': 5}, 'gps': {'max_iter': 2},
                                     'tpfc': {'ipopt_options': {'ipopt.max_iter': 30}}},
                   quick=True)

    def validate(self) -> None:
        """Raise ``ValueError`` for settings the protocol cannot run."""
        if isinstance(self.rollouts, bool) or int(self.rollouts) != self.rollouts \
                or self.rollouts < 1:
            raise ValueError(f'rollouts must be an integer >= 1, got {self.rollouts!r}')
        for name, its in self.iterations.items():
            if int(its) < 1:
                raise ValueError(f'iterations for {name} must be >= 1, got {its!r}')


@dataclass
class ColumnResult:
    """Outcome of one column on one task: rollout costs and diagnostics.

    ``costs (N,)`` rollout costs ``J``; ``cos_final (N,)`` ``cos(theta_H)``;
    ``opt_seconds`` optimisation wall time (one-iteration JIT warm-up excluded);
    ``noiseless_cost`` ``J`` of the noise-free rollout of the executed policy;
    ``gate_inside`` fraction of rollout steps inside the expert gate (NaN if not gated).
    """

    task: str
    column: str
    costs: np.ndarray
    cos_final: np.ndarray
    opt_seconds: float
    noiseless_cost: float
    gate_inside: float
    info: dict[str, object] = field(default_factory=dict)

    def percentile(self, q: float) -> float:
        """Cost percentile ``q`` in units of 1e3."""
        return float(np.percentile(self.costs, q)) / 1e3

    @property
    def p10(self) -> float:
        """10th cost percentile (x1e3)."""
        return self.percentile(10)

    @property
    def p50(self) -> float:
        """Median cost (x1e3)."""
        return self.percentile(50)

    @property
    def p90(self) -> float:
        """90th cost percentile (x1e3)."""
        return self.percentile(90)

    @property
    def success_rate(self) -> float:
        """Fraction of rollouts that end upright, ``cos(theta_H) > 0.95``."""
        return float(np.mean(self.cos_final > SUCCESS_COS))

    @property
    def paper(self) -> tuple[float, float] | None:
        """The paper's (p10, p90) for this cell, if it has one."""
        return PAPER.get(self.task, {}).get(self.column)

    def summary(self) -> dict[str, float]:
        """``{p10, p50, p90, success_rate}`` (percentiles x1e3)."""
        return {'p10': self.p10, 'p50': self.p50, 'p90': self.p90,
                'success_rate': self.success_rate}


def check_names(task_names: list[str] | tuple[str, ...],
                columns: list[str] | tuple[str, ...]) -> None:
    """Raise ``ValueError`` naming the first unknown task or column."""
    for name in task_names:
        if name not in TASKS:
            raise ValueError(f"unknown task {name!r}; choose from {', '.join(TASKS)}")
    for name in columns:
        if name not in SPECS:
            raise ValueError(f"unknown column {name!r}; choose from {', '.join(ALL_COLUMNS)}")
    if not task_names or not columns:
        raise ValueError('need at least one task and one column')


def make_task(name: str, settings: Settings) -> Task:
    """The protocol's task: the built-in one with its default (protocol) plant noise."""
    options: dict[str, Any] = {'seed': settings.task_seed}
    horizon = settings.horizon.get(name)
    if horizon is not None:
        options['horizon'] = int(horizon)
    return task_library.make(name, **options)


def _optimise_i2c(task: Task, spec: Column, iterations: int) -> tuple[Policy, float, dict]:
    from i2c_ros.solver.i2c import I2C

    mode = spec.mode
    if mode is None:
        raise ValueError(f'column {spec.name!r} has no i2c optimisation mode')

    def solver() -> I2C:
        return I2C(task, inference='cubature', mode=mode,
                   certainty_equivalent=spec.setting == 'CE', gate_probability=GATE_P)

    solver().solve(iterations=1)
    start = time.perf_counter()
    sol = solver().solve(iterations=iterations)
    seconds = time.perf_counter() - start
    info = {'iterations': iterations, 'alpha': sol.alpha,
            'expected_cost': sol.expected_cost}
    return sol.policy, seconds, info


def _optimise_baseline(task: Task, spec: Column, options: dict) -> tuple[Policy, float, dict]:
    from i2c_ros import baselines

    solvers: dict[str, Callable[..., BaselineResult]] = {
        'tpfc': baselines.tpfc, 'ilqr': baselines.ilqr, 'gps': baselines.gps}
    solve = solvers[spec.solver]
    start = time.perf_counter()
    res = solve(task, **options)
    seconds = time.perf_counter() - start
    info = {'iterations': res.iterations, 'converged': res.converged,
            'nominal_cost': res.cost}
    return res.policy, seconds, info


def executed_policy(policy: Policy, spec: Column) -> Policy:
    """The controller a column executes: expert-gated, plain linear or the baseline's."""
    if spec.execute == 'expert':
        return policy.gated(True, GATE_P)
    if spec.execute == 'linear':
        return policy.gated(False)
    return policy


def evaluate_policy(task: Task, policy: Policy, spec: Column, settings: Settings,
                    opt_seconds: float, info: dict) -> ColumnResult:
    """Roll out one executed policy on the stochastic plant and score it."""
    rolls = rollout(task, policy, n=int(settings.rollouts), seed=settings.seed)
    quiet = rollout(task, policy, n=1, seed=settings.seed,
                    process_noise=np.zeros((task.nx, task.nx)))
    k = task.upright_index
    cos_final = np.cos(rolls.states[:, -1, k]) if k is not None else np.full(
        rolls.costs.shape, np.nan)
    inside = float(np.mean(rolls.inside)) if policy.expert else float('nan')
    return ColumnResult(task=task.name, column=spec.name, costs=rolls.costs.copy(),
                        cos_final=cos_final, opt_seconds=float(opt_seconds),
                        noiseless_cost=float(quiet.costs[0]), gate_inside=inside,
                        info=dict(info))


def run_columns(task_name: str, columns: tuple[str, ...] | list[str],
                settings: Settings) -> list[ColumnResult]:
    """Optimise once for columns sharing a :attr:`Column.solve_key`, evaluate each.

    All ``columns`` must share the solve key (:func:`jobs` groups them so); the result
    list follows their order.
    """
    specs = [SPECS[c] for c in columns]
    keys = {s.solve_key for s in specs}
    if len(keys) != 1:
        raise ValueError(f'columns {list(columns)} do not share one optimisation')
    settings.validate()
    task = make_task(task_name, settings)
    spec = specs[0]
    if spec.solver == 'i2c':
        policy, seconds, info = _optimise_i2c(task, spec, int(settings.iterations[task_name]))
    else:
        policy, seconds, info = _optimise_baseline(
            task, spec, dict(settings.baseline_options.get(spec.solver, {})))
    return [evaluate_policy(task, executed_policy(policy, s), s, settings, seconds, info)
            for s in specs]


def run_column(task_name: str, column: str, settings: Settings | None = None) -> ColumnResult:
    """One column on one task under the protocol (default :class:`Settings`)."""
    check_names([task_name], [column])
    return run_columns(task_name, (column,), settings or Settings())[0]


EXPECTED_SECONDS = {('ilqr', 'pendulum'): 20.0, ('ilqr', 'cartpole'): 4.0,
                    ('gps', 'cartpole'): 3.5, ('tpfc', 'cartpole'): 3.0,
                    ('gps', 'pendulum'): 1.2, ('i2c', 'cartpole'): 1.0,
                    ('i2c', 'pendulum'): 0.4, ('tpfc', 'pendulum'): 0.3}
"""Optimisation seconds per (solver, task), medians over input-prior draws 0..9 measured
on 2 shared cores (docs/results/gps.md); iLQR on the pendulum needs 2002-2561 iterations
on five of the ten draws."""


def jobs(task_names: list[str] | tuple[str, ...],
         columns: list[str] | tuple[str, ...]) -> list[tuple[str, tuple[str, ...]]]:
    """``(task, columns)`` work items, one per optimisation, most expensive first.

    The order follows :data:`EXPECTED_SECONDS` so that a process pool finishes them with
    the least idle time.
    """
    check_names(task_names, columns)
    items: list[tuple[str, tuple[str, ...]]] = []
    for task in task_names:
        groups: dict[tuple, list[str]] = {}
        for c in columns:
            groups.setdefault(SPECS[c].solve_key, []).append(c)
        items.extend((task, tuple(cs)) for cs in groups.values())
    items.sort(key=lambda it: -EXPECTED_SECONDS.get((SPECS[it[1][0]].solver, it[0]), 1.0))
    return items
