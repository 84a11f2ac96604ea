"""i2c against the project's iLQR on a robot task (method sections 1, 4 and 8).

Both plan under certainty equivalence on the same task (same model, cost, limits and
initial inputs, ``input_prior_mean``); i2c with cubature in expert mode and its
``input_bounds`` (the task's default unless given), executed with its expert controller;
iLQR with its feedback gains about the optimum, in both of its ``limits``
(:func:`i2c_ros.baselines.ilqr`): ``ilqr`` the box-DDP (box-QP in the backward pass,
Tassa et al. 2014), ``ilqr_clamp`` the same with only the forward pass clamped.
Figures: the cost ``J`` of one noiseless rollout of each policy, and the 10th/50th/90th
percentiles of ``J`` over ``rollouts`` rollouts on the plant with
the task's process noise (the protocol of section 8, fixed seeds).

    python -m i2c_ros.evaluation.peer double_pendulum 200
    python -m i2c_ros.evaluation.peer ur5_reach 100 100 --seeds 10
    python -m i2c_ros.evaluation.peer ur5_reach 100 100 --crocoddyl tool0

:func:`seed_sweep` repeats the noisy figures over several seeds (one plan each) with the
rollouts paired: rollout ``i`` of a seed has the same noise draws for both policies.
:func:`crocoddyl_fddp` is the same comparison with crocoddyl's FDDP (when it imports).
"""
from __future__ import annotations

import json
import sys
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from i2c_ros.tasks.task import Task

if TYPE_CHECKING:
    from i2c_ros.baselines.lqr import BaselineResult
    from i2c_ros.solver.solution import Solution


def plans(task: Task, iterations: int, inference: str = 'cubature',
          input_bounds: str = 'off', limits: str = 'box'
          ) -> tuple[tuple[Solution, float], tuple[BaselineResult, float]]:
    """Both plans of the comparison, each with its solve time in seconds.

    i2c: ``iterations`` EM iterations of ``inference`` in expert mode with ``input_bounds``
    (``off``: the task's); iLQR with ``limits`` to its stopping rule; both from the task's
    ``input_prior_mean``.
    """
    from i2c_ros.solver.i2c import I2C

    start = time.perf_counter()
    sol = I2C(task, inference=inference, mode='expert',
              input_bounds=input_bounds).solve(iterations=iterations)
    i2c_seconds = time.perf_counter() - start
    return (sol, i2c_seconds), ilqr_plan(task, limits)


def ilqr_plan(task: Task, limits: str = 'box') -> tuple[BaselineResult, float]:
    """The iLQR plan with ``limits`` (``box`` or ``clamp``) and its solve time in seconds."""
    from i2c_ros.baselines import ilqr

    start = time.perf_counter()
    peer = ilqr(task, limits=limits)
    return peer, time.perf_counter() - start


def compare(task: Task, iterations: int, rollouts: int = 100, seed: int = 0,
            inference: str = 'cubature', input_bounds: str = 'off') -> dict[str, Any]:
    """The figures of the module docstring for ``task``.

    ``max_input_ratio``: the largest ``u / u_max`` (``u / u_min`` below zero) of i2c's
    posterior input means and of iLQR's plan.
    """
    from i2c_ros.evaluation.rollouts import rollout

    (mine, i2c_seconds), (peer, ilqr_seconds) = plans(task, iterations, inference,
                                                      input_bounds)
    clamp, clamp_seconds = ilqr_plan(task, 'clamp')
    quiet = np.zeros((task.nx, task.nx))
    out: dict[str, Any] = {'task': task.name, 'rollouts': rollouts, 'seed': seed,
                           'process_noise': float(task.process_noise[0, 0])}
    for name, policy, seconds in (('i2c', mine.policy, i2c_seconds),
                                  ('ilqr', peer.policy, ilqr_seconds),
                                  ('ilqr_clamp', clamp.policy, clamp_seconds)):
        noiseless = float(rollout(task, policy, n=1, seed=seed, process_noise=quiet).costs[0])
        costs = rollout(task, policy, n=rollouts, seed=seed).costs
        out[name] = {'noiseless_cost': noiseless, 'seconds': seconds,
                     'p10': float(np.percentile(costs, 10)),
                     'p50': float(np.percentile(costs, 50)),
                     'p90': float(np.percentile(costs, 90))}
    out['i2c'].update(iterations=iterations, input_bounds=mine_bounds(task, input_bounds),
                      max_input_ratio=input_ratio(task, mine.input_mean))
    for name, result in (('ilqr', peer), ('ilqr_clamp', clamp)):
        out[name].update(iterations=result.iterations, converged=result.converged,
                         nominal_cost=result.cost, max_input_ratio=input_ratio(task, result.us))
    out['noiseless_ratio'] = out['i2c']['noiseless_cost'] / out['ilqr']['noiseless_cost']
    out['p90_ratio'] = out['i2c']['p90'] / out['ilqr']['p90']
    return out


def mine_bounds(task: Task, input_bounds: str) -> str:
    """The input-bounds rule i2c planned with (``off``: the task's)."""
    return task.input_bounds if input_bounds == 'off' else input_bounds


def input_ratio(task: Task, us: np.ndarray) -> list[float]:
    """Per input, the largest ``u / u_max`` (``u / u_min`` where ``u < 0``) over the plan."""
    ratio = np.where(us > 0, us / task.u_max, us / task.u_min)
    return [float(v) for v in np.max(ratio.reshape(-1, task.nu), axis=0)]


def seed_sweep(task: Task, iterations: int, seeds: int = 10, rollouts: int = 100,
               inference: str = 'cubature') -> dict[str, Any]:
    """p90 of both policies for seeds ``0 .. seeds-1``, and how often i2c's paired rollout wins.

    ``p90_gap_percent`` is ``100 (p90_i2c / p90_ilqr - 1)`` per seed (negative: i2c better);
    ``paired_i2c_lower`` the fraction of a seed's rollouts where i2c's cost is the lower.
    """
    from i2c_ros.evaluation.rollouts import rollout

    if seeds < 1:
        raise ValueError(f'seeds must be >= 1, got {seeds}')
    (sol, _), (peer, _) = plans(task, iterations, inference)
    mine, theirs = sol.policy, peer.policy
    rows = []
    for seed in range(seeds):
        a = rollout(task, mine, n=rollouts, seed=seed).costs
        b = rollout(task, theirs, n=rollouts, seed=seed).costs
        p90_a, p90_b = float(np.percentile(a, 90)), float(np.percentile(b, 90))
        rows.append({'seed': seed, 'i2c_p90': p90_a, 'ilqr_p90': p90_b,
                     'p90_gap_percent': 100.0 * (p90_a / p90_b - 1.0),
                     'paired_i2c_lower': float(np.mean(a < b))})
    gaps = np.array([row['p90_gap_percent'] for row in rows])
    return {'task': task.name, 'iterations': iterations, 'rollouts': rollouts, 'seeds': rows,
            'p90_gap_percent': {'min': float(gaps.min()), 'median': float(np.median(gaps)),
                                'max': float(gaps.max())},
            'seeds_i2c_p90_lower': int(np.sum(gaps < 0.0))}


def crocoddyl_fddp(task: Task, frame: str, rollouts: int = 100, seed: int = 0,
                   max_iter: int = 200) -> dict[str, Any]:
    """FDDP (crocoddyl) on a URDF task without damping, input or velocity bounds in play.

    The same cost in crocoddyl's form (running terms times ``dt`` and halved, so the weights
    are ``2 W / dt``; terminal ``2 Qf``), its symplectic Euler (the task's semi-implicit
    Euler), from the task's initial inputs; the plan is scored with the task's ``J`` on the
    task's model: one noiseless rollout of ``u = u_t - K_t (x - x_t)`` and ``rollouts``
    noisy ones with the noise draws of :func:`i2c_ros.evaluation.rollouts.rollout`.
    """
    import crocoddyl  # type: ignore[import-not-found]

    from i2c_ros.tasks.robots.description import load_robot

    robot = load_robot(task.name.split(':', 1)[-1] if task.name.startswith('urdf:')
                       else {'ur5_reach': 'ur5', 'double_pendulum': 'double_pendulum'}[task.name])
    model = robot.model
    state = crocoddyl.StateMultibody(model)
    actuation = crocoddyl.ActuationModelFull(state)
    n, nu = task.nx // 2, task.nu
    x_ref = task.zT_target[:2 * n]
    p_ref = task.zT_target[2 * n:2 * n + 3]
    Q, Qf, R = np.diag(task.Q), np.diag(task.Qf), np.diag(task.R)
    fid = model.getFrameId(frame)

    def costs(scale: float, wq: np.ndarray, with_u: bool) -> Any:
        total = crocoddyl.CostModelSum(state, nu)
        total.addCost('x', crocoddyl.CostModelResidual(
            state, crocoddyl.ActivationModelWeightedQuad(scale * wq[:2 * n]),
            crocoddyl.ResidualModelState(state, x_ref, nu)), 1.0)
        total.addCost('p', crocoddyl.CostModelResidual(
            state, crocoddyl.ActivationModelWeightedQuad(scale * wq[2 * n:2 * n + 3]),
            crocoddyl.ResidualModelFrameTranslation(state, fid, p_ref, nu)), 1.0)
        if with_u:
            total.addCost('u', crocoddyl.CostModelResidual(
                state, crocoddyl.ActivationModelWeightedQuad(scale * R),
                crocoddyl.ResidualModelControl(state, task.z_target[-nu:])), 1.0)
        return total

    def action(total: Any, dt: float) -> Any:
        dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, total)
        return crocoddyl.IntegratedActionModelEuler(dam, dt)

    running = action(costs(2.0 / task.dt, Q, True), task.dt)
    terminal = action(costs(2.0, Qf, False), 0.0)
    problem = crocoddyl.ShootingProblem(task.x0, [running] * task.horizon, terminal)
    solver = crocoddyl.SolverFDDP(problem)
    start = time.perf_counter()
    us0 = list(task.clip(task.input_prior_mean))
    solver.solve(problem.rollout(us0), us0, max_iter)
    seconds = time.perf_counter() - start
    xs, us, K = np.array(solver.xs), np.array(solver.us), np.array(solver.K)

    def run(noise: float, count: int) -> np.ndarray:
        rng = np.random.default_rng(seed)
        L = np.linalg.cholesky(task.process_noise + 1e-300 * np.eye(task.nx)) if noise else \
            np.zeros((task.nx, task.nx))
        X = np.tile(task.x0, (count, 1))
        states, inputs = [X], []
        for t in range(task.horizon):
            U = task.clip(us[t] - (X - xs[t]) @ K[t].T)
            X = task.dynamics(X, U) + rng.standard_normal((count, task.nx)) @ L.T
            states.append(X)
            inputs.append(U)
        return task.cost(np.stack(states, axis=1), np.stack(inputs, axis=1))

    costs_noisy = run(1.0, rollouts)
    return {'noiseless_cost': float(run(0.0, 1)[0]), 'seconds': seconds,
            'iterations': int(solver.iter), 'crocoddyl_cost': float(solver.cost),
            'p10': float(np.percentile(costs_noisy, 10)),
            'p50': float(np.percentile(costs_noisy, 50)),
            'p90': float(np.percentile(costs_noisy, 90)),
            'max_speed': float(np.abs(xs[:, n:]).max())}


def main(argv: list[str]) -> int:
    """``peer TASK ITERATIONS [ROLLOUTS] [--seeds N | --crocoddyl FRAME]``: JSON figures."""
    from i2c_ros import tasks

    task = tasks.make(argv[0])
    if '--crocoddyl' in argv:
        print(json.dumps(crocoddyl_fddp(task, argv[argv.index('--crocoddyl') + 1]), indent=1))
        return 0
    rollouts = int(argv[2]) if len(argv) > 2 and not argv[2].startswith('--') else 100
    if '--seeds' in argv:
        seeds = int(argv[argv.index('--seeds') + 1])
        print(json.dumps(seed_sweep(task, int(argv[1]), seeds, rollouts), indent=1))
        return 0
    result = compare(task, int(argv[1]), rollouts)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == '__main__':
    from i2c_ros.numerics import jit

    jit.setup()  # entry points set numba up explicitly (i2c_ros.numerics.jit)
    sys.exit(main(sys.argv[1:]))
