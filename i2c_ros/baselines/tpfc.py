"""T-PFC: direct transcription with IPOPT plus LQR feedback, the (CE, FF) baseline.

Method section 8 and the paper's appendix ("T-PFC was implemented using the
transcription method, i.e. ``(T+1) d_x + T d_u`` state space and ``T+1`` constraints");
Parunandi & Chakravorty 2019 ("T-PFC: a trajectory-optimized perturbation feedback
control approach", RA-L): optimise the deterministic (certainty-equivalent) problem
open loop, then stabilise the optimum with time-varying LQR.

The NLP (method section 1 cost, section 7 dynamics)::

    min_{x_0..x_H, u_0..u_{H-1}}  sum_t e_t' W e_t + e_H' Qf e_H
    s.t.  x_0 = x0,  x_{t+1} = f(x_t, u_t)  (t < H),  u_min <= u_t <= u_max

``f`` and ``phi`` are written in CasADi symbolics mirroring the numpy tasks exactly
(pendulum: semi-implicit Euler; cartpole: explicit Euler; linear: ``A x + B u + a``),
with their parameters read from the task's :class:`~i2c_ros.tasks.CompiledModel` (chosen by
its compiled dynamics function), and are
checked numerically against the task's own functions before solving. The task clips
``u`` inside its dynamics; here the inputs are bounded variables, on which the clip is the
identity, so the symbolic ``f`` leaves it out (keeping the NLP smooth). IPOPT gets the
exact Hessian of the Lagrangian from CasADi.

Execution: ``u = u* + K_t (x - x*)`` with ``K_t`` from :func:`~i2c_ros.baselines.lqr.tvlqr`
on the finite-difference linearisation about the optimum and the Gauss-Newton Hessians
``2 Jg' W Jg`` of the cost (the task's ``Q``, ``R``, ``Qf`` through the feature Jacobians).
The LQR ignores the input limits; the executed input is clipped.
"""
from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from i2c_ros.baselines.derivatives import dynamics_jacobians, quadratize_cost, rollout
from i2c_ros.baselines.lqr import BaselineResult, feedback_policy, tvlqr
from i2c_ros.tasks.cartpole import cartpole_step
from i2c_ros.tasks.linear import linear_step
from i2c_ros.tasks.pendulum import pendulum_step
from i2c_ros.tasks.task import Task

IPOPT_DEFAULTS: dict[str, Any] = {
    'ipopt.print_level': 0, 'ipopt.sb': 'yes', 'print_time': False,
    'ipopt.max_iter': 1000, 'ipopt.tol': 1e-8, 'ipopt.acceptable_tol': 1e-6,
    'ipopt.bound_relax_factor': 0.0,
}


def _pendulum(p: np.ndarray, x: ca.SX, u: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Pendulum step and features, as :func:`i2c_ros.tasks.pendulum.pendulum_step`."""
    dt, m, length, d, g = (float(v) for v in p[:5])
    th, thd = x[0], x[1]
    thdd = -(3.0 * g / (2.0 * length)) * ca.sin(th + np.pi) - d * thd \
        + 3.0 * u[0] / (m * length ** 2)
    thd_new = thd + dt * thdd
    return ca.vertcat(th + dt * thd_new, thd_new), ca.vertcat(ca.sin(th), ca.cos(th), thd)


def _cartpole(p: np.ndarray, x: ca.SX, u: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Cartpole step and features, as :func:`i2c_ros.tasks.cartpole.cartpole_step`."""
    dt, g, mc, mp, length = (float(v) for v in p[:5])
    mt = mc + mp
    th, xd, thd = x[1], x[2], x[3]
    s, c = ca.sin(th), ca.cos(th)
    thdd = (-mp * length * s * c * thd ** 2 + mt * g * s - u[0] * c) / (
        length * (4.0 / 3.0 * mt - mp * c ** 2))
    xdd = (mp * length * s * thd ** 2 - mp * length * thdd * c + u[0]) / mt
    step = ca.vertcat(x[0] + dt * xd, th + dt * thd, xd + dt * xdd, thd + dt * thdd)
    return step, ca.vertcat(x[0], s, c, xd, thd)


def _linear(p: np.ndarray, x: ca.SX, u: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Linear step ``A x + B u + a`` (layout of :func:`i2c_ros.tasks.linear.linear_params`).

    The features are the state (a task with no state features drops them).
    """
    nx, nu = int(p[0]), int(p[1])
    o = 2
    A = p[o:o + nx * nx].reshape(nx, nx)
    o += nx * nx
    B = p[o:o + nx * nu].reshape(nx, nu)
    o += nx * nu
    a = p[o:o + nx]
    return ca.mtimes(ca.DM(A), x) + ca.mtimes(ca.DM(B), u) + ca.DM(a), x


_MODELS = {pendulum_step: _pendulum, cartpole_step: _cartpole, linear_step: _linear}


def symbolic_model(task: Task, check_points: int = 16, seed: int = 0,
                   atol: float = 1e-9) -> tuple[ca.Function, ca.Function]:
    """CasADi ``f(x, u) -> x'`` and ``phi(x)`` for a transcribable task.

    The model is chosen by the task's compiled dynamics (pendulum, cartpole, linear) and
    verified against ``task.dynamics``, ``task.phi`` and ``task.phi_T`` on random points
    with inputs inside the limits. Raises ``ValueError`` for anything else: no compiled
    model, an unknown model, or numpy functions that the symbolic model does not match
    (for example a task whose ``dynamics`` was replaced).
    """
    model = task.compiled
    if model is None or model.dynamics not in _MODELS:
        raise ValueError(
            f'T-PFC cannot transcribe task {task.name!r}: it needs symbolic dynamics, '
            'available only for the built-in pendulum, cartpole and linear tasks '
            '(tasks carrying their CompiledModel)')
    x = ca.SX.sym('x', task.nx)
    u = ca.SX.sym('u', task.nu)
    step, features = _MODELS[model.dynamics](np.asarray(model.params, dtype=float), x, u)
    if task.nphi == 0:
        features = ca.SX(0, 1)
    if step.shape[0] != task.nx or features.shape[0] != task.nphi:
        raise ValueError(f'T-PFC cannot transcribe task {task.name!r}: its compiled model '
                         'does not match its state or feature dimensions')
    f = ca.Function('f', [x, u], [step])
    phi = ca.Function('phi', [x], [features])
    rng = np.random.default_rng(seed)
    xs = task.x0 + rng.standard_normal((check_points, task.nx))
    lo = np.where(np.isfinite(task.u_min), task.u_min, -3.0)
    hi = np.where(np.isfinite(task.u_max), task.u_max, 3.0)
    us = lo + (hi - lo) * rng.random((check_points, task.nu))
    f_sym = np.asarray(f.map(check_points)(xs.T, us.T)).T
    f_num = task.dynamics(xs, us)
    phi_sym = np.asarray(phi.map(check_points)(xs.T)).T.reshape(check_points, task.nphi)
    checks = [(f_sym, f_num, 'dynamics')]
    if task.nphi:
        checks.append((phi_sym, task.phi(xs), 'phi'))
    if task.nzT:
        if task.nzT != task.nphi:
            raise ValueError(f'T-PFC cannot transcribe task {task.name!r}: terminal features '
                             'differ from the running features')
        checks.append((phi_sym, task.phi_T(xs), 'phi_T'))
    for sym, num, what in checks:
        if not np.allclose(sym, num, rtol=1e-9, atol=atol):
            raise ValueError(f'T-PFC cannot transcribe task {task.name!r}: its {what} '
                             'differs from the symbolic model of its compiled model id')
    return f, phi


def transcribe(task: Task) -> tuple[dict[str, ca.SX], dict[str, np.ndarray]]:
    """The NLP ``{'x', 'f', 'g'}`` and its bounds ``lbx, ubx, lbg, ubg`` (see module doc).

    Variables are ordered ``[x_0, ..., x_H, u_0, ..., u_{H-1}]``: ``(H+1) nx + H nu`` of
    them; constraints ``x_0 - x0`` and ``x_{t+1} - f(x_t, u_t)``: ``H+1`` blocks.
    """
    H, nx, nu, nphi = task.horizon, task.nx, task.nu, task.nphi
    f, phi = symbolic_model(task)
    w = ca.SX.sym('w', (H + 1) * nx + H * nu)
    X = ca.reshape(w[:(H + 1) * nx], nx, H + 1)
    U = ca.reshape(w[(H + 1) * nx:], nu, H)
    defects = X[:, 1:] - f.map(H)(X[:, :H], U)
    g = ca.vertcat(X[:, 0] - ca.DM(task.x0), ca.vec(defects))
    W, z = task.W, task.z_target
    terminal: ca.SX | int
    if nphi:
        e = ca.vertcat(phi.map(H)(X[:, :H]), U) - ca.repmat(ca.DM(z), 1, H)
        eT = phi(X[:, H]) - ca.DM(task.zT_target)
        terminal = ca.mtimes([eT.T, ca.DM(task.Qf), eT])
    else:
        e = U - ca.repmat(ca.DM(z), 1, H)
        terminal = 0
    J = ca.sum2(ca.sum1(e * ca.mtimes(ca.DM(W), e))) + terminal
    bounds = {
        'lbx': np.concatenate([np.full((H + 1) * nx, -np.inf), np.tile(task.u_min, H)]),
        'ubx': np.concatenate([np.full((H + 1) * nx, np.inf), np.tile(task.u_max, H)]),
        'lbg': np.zeros((H + 1) * nx), 'ubg': np.zeros((H + 1) * nx),
    }
    return {'x': w, 'f': J, 'g': g}, bounds


def tpfc(task: Task, us0: np.ndarray | None = None,
         ipopt_options: dict[str, Any] | None = None) -> BaselineResult:
    """Solve the transcribed problem with IPOPT and wrap the optimum with TV-LQR feedback.

    ``us0`` initial inputs (default the task's ``input_prior_mean``); the initial states
    are their rollout. ``ipopt_options`` override :data:`IPOPT_DEFAULTS` (CasADi
    ``nlpsol`` keys, e.g. ``{'ipopt.max_iter': 200}``). ``cost_history`` is IPOPT's
    objective per iteration (of possibly infeasible iterates); ``converged`` is IPOPT's
    success flag; ``info`` holds the return status, the largest dynamics defect, IPOPT's
    own wall time and the LQR cost-to-go Hessians. IPOPT's default bound relaxation is
    switched off (``bound_relax_factor = 0``) so the returned inputs lie inside the limits
    exactly: on the swing-ups a ``1e-8`` overshoot, clipped by the plant, grows to
    ``1e-2`` in the state by the end of the horizon. Stopping rule: IPOPT's own test
    (``ipopt.tol = 1e-8``), interior-point step control as IPOPT's defaults, cap
    ``ipopt.max_iter = 1000``, which the protocol's runs do not reach (input-prior draws
    0..9: 282-378 iterations on the pendulum, 459-553 on the cartpole, every one
    ``converged``, docs/results/gps.md). Raises ``ValueError`` for tasks it cannot
    transcribe.
    """
    start = time.perf_counter()
    nlp, bounds = transcribe(task)
    H, nx, nu = task.horizon, task.nx, task.nu
    us_init = task.clip(np.array(task.input_prior_mean if us0 is None else us0, dtype=float))
    xs_init = rollout(task, us_init)
    w0 = np.concatenate([xs_init.ravel(), us_init.ravel()])
    options = dict(IPOPT_DEFAULTS)
    options.update(ipopt_options or {})
    solver = ca.nlpsol('tpfc', 'ipopt', nlp, options)
    solve_start = time.perf_counter()
    sol = solver(x0=w0, **bounds)
    solve_time = time.perf_counter() - solve_start
    stats = solver.stats()
    w = np.asarray(sol['x']).ravel()
    xs = w[:(H + 1) * nx].reshape(H + 1, nx)
    us = w[(H + 1) * nx:].reshape(H, nu)
    defect = float(np.max(np.abs(np.asarray(sol['g'])))) if sol['g'].numel() else 0.0
    A, B = dynamics_jacobians(task, xs, us)
    cq = quadratize_cost(task, xs, us)
    K, P = tvlqr(A, B, cq.lxx, cq.luu, cq.lux, cq.lxx_T)
    policy = feedback_policy(task, xs, us, K)
    history = [float(v) for v in stats.get('iterations', {}).get('obj', [])]
    return BaselineResult(
        name='tpfc', policy=policy, xs=xs, us=us, cost=float(task.cost(xs, us)),
        cost_history=history, iterations=int(stats.get('iter_count', len(history))),
        converged=bool(stats.get('success', False)),
        wall_time=time.perf_counter() - start,
        info={'return_status': stats.get('return_status'), 'max_defect': defect,
              'ipopt_time': solve_time, 'riccati': P,
              'gains': K})
