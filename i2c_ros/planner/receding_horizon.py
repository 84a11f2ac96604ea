"""Receding-horizon i2c: warm-started replanning and commands from the current plan.

ROS-free: the planner node owns time, threads and messages and calls this. A :class:`Plan`
is immutable; :meth:`RecedingHorizon.replan` builds a new one and swaps the reference in
one assignment, so a command computed concurrently sees either the old or the new plan.
Time: the plan's step index of a state stamped ``s`` is ``round((s - origin) / dt)``
(:meth:`Plan.index`), the one place that maps stamps to steps.

Run-time changes (method section 5's warm start carries over them)::

    planner.set_goal(goal, x) -> Task      # apply_goal (i2c_ros.planner.goals); GoalError
    planner.set_weights(**weights) -> Task  # apply_weights (i2c_ros.planner.weights)
    planner.set_task(task)                  # any valid task of the same sizes and step

each takes effect at the next :meth:`~RecedingHorizon.replan`, warm-started from the
current plan shifted as usual: only targets and weights change, so the solver is rebuilt
from the new task (a check of the task and a factorisation of its weights, no new code:
the compiled model is the task's). A change arriving while another waits builds on it.
Joint limits: each :class:`ReplanResult` gives the new plan's ``planned_violation_max``
(:func:`violation_max`), computed when read; with a ``limit_confidence`` each replan's
posterior sets the chance margins of the next (:mod:`i2c_ros.planner.chance`).
Safe start: :meth:`~RecedingHorizon.first_plan` solves cold from the first received state
with that state's stamp as the origin (the warm-up from ``q0`` only prepares the solver);
:mod:`i2c_ros.planner.start` gives the outputs to send until then.
"""
from __future__ import annotations

import math
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from i2c_ros.planner.chance import tightened_for
from i2c_ros.planner.goals import Goal, apply_goal
from i2c_ros.planner.policy_steps import steps_to_send
from i2c_ros.planner.weights import apply_weights
from i2c_ros.solver.constants import SolverError
from i2c_ros.solver.i2c import I2C, Solution
from i2c_ros.solver.limits import planned_violation
from i2c_ros.solver.options import PlannerOptions
from i2c_ros.solver.policy import Action, Policy
from i2c_ros.tasks import Task
from i2c_ros.tasks.validation import validate_task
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

    def message(self, steps: int = 0, dtype: str = 'float64', period_s: float | None = None
                ) -> PolicyMessage:
        """The policy message of this plan's first ``steps`` steps, rows as ``dtype``.

        ``steps`` as the planner's ``policy_steps`` takes it: 0 all,
        :data:`~i2c_ros.planner.policy_steps.AUTO` (-1) the steps a plant executes until
        the next replan's message arrives, for replans ``period_s`` apart
        (:func:`~i2c_ros.planner.policy_steps.needed_steps`). Raises ``ValueError`` for a
        plan without a time origin (a warm-up plan before the first state), other negative
        ``steps``, ``AUTO`` without a positive period or a ``dtype`` the format does not
        have (:meth:`PolicyMessage.of_policy
        <i2c_ros.wire.policy_message.PolicyMessage.of_policy>`).
        """
        if self.origin_ns is None:
            raise ValueError('the plan has no time origin yet (a warm-up plan)')
        if steps < 0:
            steps = steps_to_send(steps, math.nan if period_s is None else period_s,
                                  self.dt_ns * 1e-9)
        return PolicyMessage.of_policy(self.policy, self.origin_ns, self.dt_ns, steps, dtype)


@dataclass(frozen=True)
class ReplanResult:
    """What one replan did (for diagnostics)."""

    plan: Plan
    solve_ms: float
    iterations: int
    cold: bool
    shift: int
    solver: I2C | None = field(default=None, repr=False, compare=False)
    """The solver of the plan (its task's joint limits), for :attr:`planned_violation_max`."""

    @cached_property
    def planned_violation_max(self) -> float:
        """The plan's largest planned probability of a joint-limit violation (0: none).

        Over the joints and the horizon (:func:`violation_max`; 0 without joint limits or a
        solver). Computed when first read (the planner status reads it about once a
        second), not on the replan's path.
        """
        return 0.0 if self.solver is None else violation_max(self.solver, self.plan.solution)


def violation_max(solver: I2C, sol: Solution) -> float:
    """The largest planned probability of violating a joint limit, over joints and horizon.

    The maximum of :func:`~i2c_ros.solver.limits.planned_violation`'s position and velocity
    values (the E-step's posterior state marginals of ``sol`` against the URDF limits,
    method section 2); 0 for a task without joint limits.
    """
    positions, velocities = planned_violation(solver, sol)
    both = np.concatenate([np.ravel(positions), np.ravel(velocities)])
    return float(both.max()) if both.size else 0.0


class RecedingHorizon:
    """Warm-started i2c replanning about the newest state (method sections 2-5)."""

    def __init__(self, base_task: Task,
                 options: PlannerOptions | Mapping[str, object] | None = None) -> None:
        self.base_task = base_task
        self.options = PlannerOptions()
        self.plan: Plan | None = None
        self._cold = True
        self._pending: Task | None = None
        self._lock = threading.Lock()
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
        task, solver = self._solver(self.base_task, new)
        if self.options.cold_changes(new):
            self._cold = True
        self.options, self.task, self.solver = new, task, solver
        if self.plan is not None and not self._cold:
            self.plan = self._plan(self.plan.solution, self.plan.origin_ns)

    @staticmethod
    def _solver(base: Task, options: PlannerOptions) -> tuple[Task, I2C]:
        """The planning task (horizon and noise of ``options``) of ``base`` and its solver."""
        task = base.with_options(horizon=options.resolved('horizon', task_default=base.horizon))
        noise = options.resolved('model_process_noise')  # None: the task's
        if noise is not None:
            task = task.with_options(process_noise=noise * np.eye(task.nx))
        return task, I2C(task, options.solver)

    def set_task(self, task: Task) -> None:
        """Plan for ``task`` from the next replan on, warm-started (module docstring).

        ``task`` must be valid (:func:`~i2c_ros.tasks.validation.validate_task`) and have
        the base task's sizes (``nx``, ``nu``, the features) and step; otherwise
        ``ValueError`` and nothing changes.
        """
        validate_task(task)
        base = self.base_task
        sizes = ('nx', 'nu', 'nphi', 'nzT', 'dt')
        different = [s for s in sizes if getattr(task, s) != getattr(base, s)]
        if different:
            raise ValueError(f'the new task differs from {base.name!r} in {different}; '
                             'build a new planner for it')
        with self._lock:
            self._pending = task

    def next_task(self) -> Task:
        """The task the next replan plans for: a waiting change, else the base task."""
        pending = self._pending
        return self.base_task if pending is None else pending

    def set_goal(self, goal: Goal, x: np.ndarray) -> Task:
        """:func:`~i2c_ros.planner.goals.apply_goal` from state ``x``, for the next replan.

        A bad goal raises :class:`~i2c_ros.planner.goals.GoalError` and changes nothing.
        """
        with self._lock:
            task = apply_goal(self.next_task(), goal, x)
            self._pending = task
        return task

    def set_weights(self, **weights: float) -> Task:
        """:func:`~i2c_ros.planner.weights.apply_weights`, for the next replan.

        A bad weight raises :class:`~i2c_ros.tasks.weights.WeightError` and changes nothing.
        """
        with self._lock:
            task = apply_weights(self.next_task(), **weights)
            self._pending = task
        return task

    @property
    def pending(self) -> bool:
        """Whether a goal, weight or task change waits for the next replan."""
        return self._pending is not None

    def _take_pending(self) -> None:
        """Adopt a waiting task: new solver, same warm start (module docstring)."""
        with self._lock:
            task, self._pending = self._pending, None
        if task is None:
            return
        planning, solver = self._solver(task, self.options)
        self.base_task, self.task, self.solver = task, planning, solver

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

    def first_plan(self, x: np.ndarray, stamp_ns: int) -> ReplanResult:
        """The first plan of a run: a cold solve from the received state ``x``.

        Its origin is ``stamp_ns`` (the state's stamp), so commands follow it from that
        state on; a warm-up plan solved from ``q0`` is not used as its warm start (the
        robot may be anywhere). Waiting goals and weights apply. On failure
        (:class:`SolverError`) no plan from a state exists yet (:attr:`started` stays
        false) and the caller keeps its start output.
        """
        self._cold = True
        return self.replan(x, stamp_ns)

    @property
    def started(self) -> bool:
        """Whether the current plan was solved from a received state (has a time origin)."""
        plan = self.plan
        return plan is not None and plan.origin_ns is not None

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
            self._take_pending()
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
        solver = self.solver
        self._tighten(sol)
        solve_ms = 1e3 * (time.perf_counter() - start)
        return ReplanResult(plan, solve_ms, iterations, cold, shift, solver)

    def _tighten(self, sol: Solution) -> None:
        """The chance margins of ``sol`` for the next replan (:mod:`~i2c_ros.planner.chance`)."""
        tight = tightened_for(self.task, sol)
        if tight is not None:
            self.task, self.solver = tight, I2C(tight, self.solver.options)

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


__all__ = ['Plan', 'RecedingHorizon', 'ReplanResult', 'SolverError', 'violation_max']
