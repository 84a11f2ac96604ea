"""Optimisation schedules of a cold expert-mode solve (docs/results/claim.md).

The paper's expert mode (section IV-A; method section 2, step 1) is meant to "match
the open-loop optima but with the closed-loop variance reduction". Started from the
uninformative first iteration, the expert mode can settle in another basin than the
open-loop mode (the cartpole from input-prior draw 0: 84.3e3 against 76.1e3). Two
schedules, both plain EM with the method's modes:

- ``open_loop_first``: ``n`` open-loop (FF) iterations, then expert iterations warm-started
  from the FF posterior (its joint, gains and alpha), ``n + m`` = the budget;
- ``tempered``: expert mode from an input prior whose variance is ``tempered_prior_scale``
  times the task's (a wider first exploration of the inputs, the tempering of the prior);
- ``best``: the expert-only run, ``open_loop_first`` and ``tempered``, each with the full
  budget; the solution whose linear policy costs least on the **noise-free model** is kept
  (among the candidates that finished: one whose E-step fails is left out, with its
  reason in ``extras['schedule']['failed']``; the solve fails only if all three do). Under
  certainty equivalence that is the planner's own estimate of a policy's cost (its
  model has no noise); it uses nothing of the evaluation's rollouts.

The alpha path, expected costs and gate weights of the result are those of its last
phase; ``extras['schedule']`` records what ran and what was kept.
"""
from __future__ import annotations

import copy
from dataclasses import replace
from typing import Protocol, TypeVar

import numpy as np

from i2c_ros.solver import constants
from i2c_ros.solver.constants import SolverError
from i2c_ros.solver.options import SolverOptions
from i2c_ros.solver.policy import Policy
from i2c_ros.solver.solution import Solution
from i2c_ros.tasks import Task

S = TypeVar('S', bound='Solver')


class Solver(Protocol):
    """What a schedule needs of the solver (:class:`~i2c_ros.solver.i2c.I2C`)."""

    task: Task
    options: SolverOptions
    mode: int
    input_prior_cov: np.ndarray

    def solve(self, iterations: int = 1, x0: object = None,
              warm_start: Solution | None = None, shift: int = 0,
              x0_cov: object = None) -> Solution:
        """Run EM iterations (:meth:`I2C.solve`)."""


def model_cost(task: Task, policy: Policy, x0: np.ndarray) -> float:
    """Cost ``J`` (method section 1) of the linear policy on the noise-free model from ``x0``."""
    H = policy.horizon
    xs = np.empty((1, H + 1, task.nx))
    us = np.empty((1, H, task.nu))
    x = np.asarray(x0, dtype=float)[None, :]
    xs[0, 0] = x[0]
    for t in range(H):
        u = task.clip(policy.k[t] + x @ policy.K[t].T)
        x = task.dynamics(x, u)
        us[0, t], xs[0, t + 1] = u[0], x[0]
    return float(task.cost(xs, us)[0])


def variant(solver: S, mode: str) -> S:
    """A copy of ``solver`` in ``mode`` with the plain (expert-only) schedule."""
    other = copy.copy(solver)
    other.options = replace(solver.options, mode=mode, schedule='expert')
    other.mode = constants.MODES[mode]
    return other


def tempered(solver: Solver, iterations: int, x0: np.ndarray, S0: np.ndarray) -> Solution:
    """Expert mode from the input prior with its variance times ``tempered_prior_scale``."""
    scale = solver.options.tempered_prior_scale
    other = variant(solver, solver.options.mode)
    other.input_prior_cov = solver.input_prior_cov * float(scale)
    sol = other.solve(iterations=iterations, x0=x0, x0_cov=S0)
    sol.extras['schedule'] = {'ran': 'tempered', 'scale': scale}
    return sol


def open_loop_first(solver: Solver, iterations: int, x0: np.ndarray, S0: np.ndarray
                    ) -> Solution:
    """``n`` FF iterations, then expert iterations warm-started from them (``n + m = it``)."""
    n = min(int(solver.options.open_loop_iterations), iterations - 1)
    ff = variant(solver, 'open_loop').solve(iterations=n, x0=x0, x0_cov=S0)
    sol = variant(solver, solver.options.mode).solve(iterations=iterations - n, x0=x0,
                                                  x0_cov=S0, warm_start=ff, shift=0)
    sol.seconds += ff.seconds
    sol.extras['schedule'] = {'ran': 'open_loop_first', 'open_loop_iterations': n}
    return sol


def solve(solver: Solver, iterations: int, x0: np.ndarray, S0: np.ndarray) -> Solution:
    """A cold solve under the ``schedule`` option (``open_loop_first``, ``tempered``, ``best``)."""
    options = solver.options
    if options.schedule == 'open_loop_first':
        return open_loop_first(solver, iterations, x0, S0)
    if options.schedule == 'tempered':
        return tempered(solver, iterations, x0, S0)
    candidates: dict[str, Solution] = {}
    failed: dict[str, SolverError] = {}
    for name in ('expert', 'open_loop_first', 'tempered'):
        try:
            if name == 'expert':
                candidates[name] = variant(solver, options.mode).solve(
                    iterations=iterations, x0=x0, x0_cov=S0)
            elif name == 'open_loop_first':
                candidates[name] = open_loop_first(solver, iterations, x0, S0)
            else:
                candidates[name] = tempered(solver, iterations, x0, S0)
        except SolverError as error:
            failed[name] = error
    if not candidates:
        raise failed['expert']
    costs = {name: model_cost(solver.task, c.policy, x0) for name, c in candidates.items()}
    keep = min(costs, key=lambda name: costs[name])  # ties: the first, expert
    sol = candidates[keep]
    sol.seconds = sum(c.seconds for c in candidates.values())
    sol.extras['schedule'] = {'ran': 'best', 'kept': keep, 'model_costs': costs,
                              'open_loop_iterations': min(options.open_loop_iterations,
                                                          iterations - 1),
                              'tempered_prior_scale': options.tempered_prior_scale}
    if failed:
        sol.extras['schedule']['failed'] = {name: str(e) for name, e in failed.items()}
    return sol
