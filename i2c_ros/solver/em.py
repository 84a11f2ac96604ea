"""The compiled EM loop: E-steps and the M-step for alpha without leaving compiled code.

Method sections 2 (E-step) and 5 (M-step, and the posterior of each iteration
becoming the next prior). :func:`em_compiled` is the solver's entry point for tasks with a
compiled model (:mod:`i2c_ros.tasks.model`); :class:`~i2c_ros.solver.i2c.I2C` calls it in
chunks so that Ctrl-C is seen between calls.
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.numerics.jit import entry
from i2c_ros.solver.active_set import active_factor
from i2c_ros.solver.box_prior import box_factor
from i2c_ros.solver.constants import BOUNDS_ACTIVE, BOUNDS_NUV, OK
from i2c_ros.solver.estep import e_step
from i2c_ros.solver.mstep import alpha_update
from i2c_ros.solver.passes import AlphaRule, Cost, Model, Pass, Settings, Terminal, scratch
from i2c_ros.tasks.model import FUNCTION_TYPES


@entry(*FUNCTION_TYPES)
def em_compiled(dynamics: object, features: object, terminal_features: object,
                dynamics_jacobian: object, features_jacobian: object, params: np.ndarray,
                jacobians: bool, s: Settings, x0: np.ndarray, S0: np.ndarray, cost: Cost,
                terminal: Terminal, betas: np.ndarray, alpha: float, rule: AlphaRule,
                out: Pass, alphas: np.ndarray, costs: np.ndarray) -> tuple[int, int]:
    """``len(betas)`` EM iterations (method sections 2 and 5).

    On entry ``(out.ms, out.Ss)`` hold the prior joint of the first iteration; each
    E-step's posterior becomes the next prior in place. ``cost.F``, ``cost.FT``: the
    unscaled square-root factors of the running and terminal weights (each iteration uses
    ``sqrt(alpha) F``); ``betas``: the covariance-control temperature of each iteration.
    Under ``BOUNDS_NUV`` the box factor of each input is re-estimated from the prior of
    each iteration (:func:`~i2c_ros.solver.box_prior.box_factor`, in ``s.box_mean``,
    ``s.box_var``), under ``BOUNDS_ACTIVE`` only on the inputs on or past a bound
    (:func:`~i2c_ros.solver.active_set.active_factor`). Writes ``alphas`` (the alpha of
    each iteration, then the final one) and ``costs`` (expected cost under each
    posterior). Returns ``(status, iteration)``:
    ``(OK, len(betas))`` or the failing status and 1-based iteration.
    """
    model = Model(dynamics, features, terminal_features, dynamics_jacobian, features_jacobian,
                  params, jacobians)
    iterations = betas.shape[0]
    H, n = out.ms.shape
    F, FT = cost.F, cost.FT
    scaled = Cost(np.empty_like(F), cost.zstar, np.empty_like(FT), cost.zTstar, cost.W,
                  cost.Qf)
    expected = np.empty(2)
    scr = scratch(s.rule, H, x0.shape[0], n, F.shape[0], FT.shape[0], F.shape[1], FT.shape[1])
    for it in range(iterations):
        r = math.sqrt(alpha)
        for i in range(F.shape[0]):
            for j in range(F.shape[1]):
                scaled.F[i, j] = r * F[i, j]
        for i in range(FT.shape[0]):
            for j in range(FT.shape[1]):
                scaled.FT[i, j] = r * FT[i, j]
        if s.bounds == BOUNDS_NUV:
            box_factor(out.ms, out.Ss, x0.shape[0], s.lo, s.hi, s.box_weight, alpha,
                       s.box_mean, s.box_var)
        elif s.bounds == BOUNDS_ACTIVE:
            active_factor(out.ms, out.Ss, x0.shape[0], s.lo, s.hi, s.box_weight, alpha,
                          s.box_mean, s.box_var)
        status = e_step(model, s, x0, S0, out.ms, out.Ss, scaled, terminal, betas[it], out,
                        expected, scr)
        if status != OK:
            return status, it + 1
        alphas[it] = alpha
        costs[it] = expected[0] + expected[1]
        if rule.adaptive:
            alpha = min(alpha_update(alpha, costs[it], rule.n_obs, rule.damping),
                        max(rule.ceiling, alpha))
    alphas[iterations] = alpha
    return OK, iterations
