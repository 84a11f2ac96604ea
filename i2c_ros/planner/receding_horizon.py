"""Receding-horizon i2c: warm-started replanning and commands from the current plan.

ROS-free: the planner node owns time, threads and messages and calls this. A :class:`Plan`
is immutable; :meth:`RecedingHorizon.replan` builds a new one and swaps the reference in
one assignment, so a command computed concurrently sees either the old or the new plan.
Time: the plan's step index of a state stamped ``s`` is ``round((s - origin) / dt)``
(:meth:`Plan.index`), the one place that maps stamps to steps.
"""
from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from i2c_ros.solver.constants import SolverError
from i2c_ros.solver.i2c import I2C, Solution
from i2c_ros.solver.options import PlannerOptions
from i2c_ros.solver.policy import Action, Policy
from i2c_ros.tasks import Task
from i2c_ros.wire.policy_message import PolicyMessage


@dataclass(frozen=True)
class Plan:
    """A solution, its executable policy and the stamp (ns) its step 0 stands for."""

    solution: Solution
    policy: Policy
    origin_ns: int | None
    dt_ns: int

    def index(self, stamp_ns: int) -> int:
        """Step index of a state stamped ``stamp_ns`` (clamped to the horizon)."""
        if self.origin_ns is None:
            return 0
        i = int(round((stamp_ns - self.origin_ns) / self.dt_ns))
        return min(max(i, 0), self.policy.horizon - 1)

    def act(self, x: np.ndarray, stamp_ns: int) -> Action:
        """The command for state ``x`` stamped ``stamp_ns``."""
        return self.policy.act(self.index(stamp_ns), x)

    def message(self, steps: int = 0) -> PolicyMessage:
        """The policy message of this plan's first ``steps`` steps (0: all).

        Raises ``ValueError`` for a plan without a time origin (a warm-up plan before the
        first state) or a negative ``steps``.
        """
        if self.origin_ns is None:
            raise ValueError('the plan has no time origin yet (a warm-up plan)')
        return PolicyMessage.of_policy(self.policy, self.origin_ns, self.dt_ns, steps)


@dataclass(frozen=True)
class ReplanResult:
    """What one replan did (for diagnostics)."""

    plan: Plan
    solve_ms: float
    iterations: int
    cold: bool
    shift: int


class RecedingHorizon:
    """Warm-started i2c replanning about the newest state (method sections 2-5)."""

    def __init__(self, base_task: Task,
                 options: PlannerOptions | Mapping[str, object] | None = None) -> None:
        self.base_task = base_task
        self.options = PlannerOptions()
        self.plan: Plan | None = None
        self._cold = True
        self.configure(PlannerOptions() if options is None else options)

    def configure(self, options: PlannerOptions | Mapping[str, object]) -> None:
        """Apply options; a change of a cold one (horizon, alpha, priors) restarts cold.

        A :class:`~i2c_ros.solver.options.PlannerOptions` replaces the current options. A mapping
        updates them: its option values are validated (:class:`~i2c_ros.solver.options.
        OptionsError`, a ``ValueError``, one reason per bad value) and other names,
        such as a node's own parameters in a config file, are left to their owner.
        """
        new = options if isinstance(options, PlannerOptions) else \
            self.options.updated(options, ignore_unknown=True)
        task = self.base_task.with_options(
            horizon=new.resolved('horizon', task_default=self.base_task.horizon))
        noise = new.resolved('model_process_noise')  # None: the task's
        if noise is not None:
            task = task.with_options(process_noise=noise * np.eye(task.nx))
        solver = I2C(task, new.solver)
        if self.options.cold_changes(new):
            self._cold = True
        self.options, self.task, self.solver = new, task, solver
        if self.plan is not None and not self._cold:
            self.plan = self._plan(self.plan.solution, self.plan.origin_ns)

    def reset(self) -> None:
        """Forget the warm start: the next replan starts cold from the input prior."""
        self._cold = True

    def _refreshed(self, sol: Solution) -> Solution:
        """The warm start with each cell's conditional input covariance reset to the prior.

        The posterior of one replan becomes the prior of the next (method section 5), so
        without a reset every replan would add the cost's precision again and the plan
        would stiffen without bound over a run. The means and gains are kept: ``K = Sp_ux
        Sp_x^-1`` and ``Sigma_{u|x}`` becomes the input prior covariance.
        """
        if not self.options.refresh_input_cov:
            return sol
        nx = self.task.nx
        S = sol.joint_cov.copy()
        Sx, Sux = S[:, :nx, :nx], S[:, nx:, :nx]
        K = np.swapaxes(np.linalg.solve(Sx, np.swapaxes(Sux, 1, 2)), 1, 2)
        S[:, nx:, nx:] = self.solver.input_prior_cov + np.einsum('tij,tjk,tlk->til', K, Sx, K)
        return replace(sol, joint_cov=S)

    def _plan(self, sol: Solution, origin_ns: int | None) -> Plan:
        chosen = self.solver.options
        expert = self.options.expert_execution and chosen.mode == 'expert'
        policy = sol.policy.gated(expert, chosen.gate_probability)
        return Plan(sol, policy, origin_ns, int(round(self.task.dt * 1e9)))

    def warm_up(self, x0: np.ndarray | None = None) -> ReplanResult:
        """Cold solve from ``x0`` (default the task's) before any state; origin unset."""
        return self.replan(self.task.x0 if x0 is None else x0, None)

    def replan(self, x: np.ndarray, stamp_ns: int | None) -> ReplanResult:
        """Re-optimise from state ``x`` stamped ``stamp_ns``.

        On failure (:class:`SolverError`) the current plan stays and the next replan starts
        cold from the input prior.
        """
        start = time.perf_counter()
        prev = self.plan
        shift = 0
        cold = self._cold or prev is None
        try:
            if cold or prev is None:
                iterations = self.options.warmup_iterations
                sol = self.solver.solve(iterations=iterations, x0=x)
            else:
                iterations = self.options.iterations_per_replan
                if self.options.predict_ahead and prev.origin_ns is not None \
                        and stamp_ns is not None:
                    x, stamp_ns = self._ahead(prev, x, stamp_ns)
                if prev.origin_ns is not None and stamp_ns is not None:
                    shift = max(0, int(round((stamp_ns - prev.origin_ns) / prev.dt_ns)))
                sol = self.solver.solve(iterations=iterations, x0=x,
                                        warm_start=self._refreshed(prev.solution), shift=shift)
            finite = all(np.all(np.isfinite(a)) for a in (
                sol.policy.K, sol.policy.k, sol.policy.Sigma, sol.policy.mu, sol.policy.Su))
            if not finite or not np.isfinite(sol.alpha):
                raise SolverError('the new policy is not finite')
        except (SolverError, ValueError, np.linalg.LinAlgError) as err:
            self._cold = True
            raise SolverError(str(err)) from err
        plan = self._plan(sol, stamp_ns)
        self.plan = plan
        self._cold = False
        return ReplanResult(plan, 1e3 * (time.perf_counter() - start), iterations, cold, shift)

    def _ahead(self, prev: Plan, x: np.ndarray, stamp_ns: int) -> tuple[np.ndarray, int]:
        """The state one step after ``x`` under ``prev``'s command, on the model, and its stamp.

        The state ``x`` is answered by the current plan while the replan runs, so the new
        plan's first command goes to the next state; solving from the model's prediction of
        that state (``predict_ahead``) keeps the new plan's start where the plant will be,
        instead of one step behind it (the usual compensation of an MPC's computation
        delay).
        """
        u = prev.act(x, stamp_ns).u
        ahead = self.task.dynamics(np.asarray(x, float)[None], np.asarray(u, float)[None])[0]
        return ahead, stamp_ns + prev.dt_ns

    def adopt_origin(self, stamp_ns: int) -> bool:
        """Give the warm-up plan its time origin (the first state's stamp); whether it did."""
        plan = self.plan
        if plan is not None and plan.origin_ns is None:
            self.plan = Plan(plan.solution, plan.policy, stamp_ns, plan.dt_ns)
            return True
        return False


__all__ = ['Plan', 'RecedingHorizon', 'ReplanResult', 'SolverError']
