"""crocoddyl's BoxFDDP on the project's UR5 reach, in the peer's own environment.

Standalone: it imports no i2c_ros (the peer's environment, .venv-peer-crocoddyl from
scripts/peers/setup-crocoddyl.sh, has crocoddyl 3.1.0 on pin 3.8.0, the package's has pin
4.1.0). It reads the task's numbers that scripts/peers/export_task.py wrote from the
project's task and builds the same problem in crocoddyl's form::

    .venv-peer-crocoddyl/bin/python scripts/peers/crocoddyl_ur5.py task.json > peer.json

- Model: the URDF by path (``pinocchio.buildModelFromUrdf``), the task's gravity and
  armature; free forward dynamics (ABA) with full actuation and crocoddyl's symplectic
  Euler (``v' = v + dt a``, ``q' = q + dt v'``), which is the task's semi-implicit Euler
  (method section 7) without its soft velocity bound: crocoddyl has none, so where the
  plan exceeds ``v_max`` the two models part (``steps_above_v_max`` counts those steps).
  A task with damping or friction is refused (the free dynamics have neither).
- Cost: the task's ``J`` (method section 1). crocoddyl integrates the running cost times
  ``dt`` and its weighted-quadratic activation halves it, so the running weights are
  ``2 W / dt`` and the terminal ones ``2 Qf``; then crocoddyl's cost is ``J`` itself.
- Limits: the task's ``u_min``/``u_max`` as the actions' control bounds, solved by
  BoxFDDP (box-QP in the backward pass, clamped forward pass), from the task's initial
  inputs (the ones the project's iLQR starts from), or with ``--init`` from another plan's
  inputs (to check that the project's iLQR optimum is a solution of this problem too).

Output JSON: the cost, iterations, whether it converged, the final regularisation (large:
the gains ``K`` are shrunk by it), ms per iteration (the solve's
wall time over its iterations, median and minimum over ``--repeats`` solves from the same
start), ``max |u| / u_max`` per joint, the peak speed, the checks of the model against the
project's (tool point at ``q0``, gravity torque at ``q*``, one step) and the plan: ``xs``,
``us`` and crocoddyl's gains ``K`` (its controller is ``u = us - K (x - xs)``; with
``--recompute-gains`` those of :func:`final_gains`), for
scripts/peers/evaluate_peer.py to roll out with the project's own code.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import crocoddyl  # type: ignore[import-not-found]
import numpy as np
import pinocchio as pin  # type: ignore[import-untyped]

BIG = 1e20
"""The stand-in for an infinite joint limit (module docstring of :func:`limit_cost`)."""


def robot_model(spec: dict[str, Any]) -> Any:
    """The Pinocchio model of the task's URDF, with the task's gravity and armature."""
    if np.any(np.asarray(spec['damping'])) or np.any(np.asarray(spec['friction'])):
        raise SystemExit('the task has joint damping or friction; crocoddyl\'s free forward '
                         'dynamics model neither')
    model = pin.buildModelFromUrdf(spec['urdf'])
    names = [str(n) for n in list(model.names)[1:]]
    if names != spec['joint_names'] or model.nq != model.nv:
        raise SystemExit(f'{spec["urdf"]}: joints {names} (nq {model.nq}), the task has '
                         f'{spec["joint_names"]}')
    model.gravity.linear = np.asarray(spec['gravity'], dtype=float)
    model.armature = np.asarray(spec['armature'], dtype=float)
    return model


def cost_sum(state: Any, spec: dict[str, Any], frame: int, terminal: bool) -> Any:
    """The running (or terminal) cost of ``J`` in crocoddyl's scaling (module docstring)."""
    n, nu = state.nv, len(spec['u_max'])
    target = np.asarray(spec['zT_target'] if terminal else spec['z_target'], dtype=float)
    weights = np.asarray(spec['Qf'] if terminal else spec['Q'], dtype=float)
    scale = 2.0 if terminal else 2.0 / spec['dt']
    total = crocoddyl.CostModelSum(state, nu)
    total.addCost('x', crocoddyl.CostModelResidual(
        state, crocoddyl.ActivationModelWeightedQuad(scale * weights[:2 * n]),
        crocoddyl.ResidualModelState(state, target[:2 * n], nu)), 1.0)
    total.addCost('p', crocoddyl.CostModelResidual(
        state, crocoddyl.ActivationModelWeightedQuad(scale * weights[2 * n:2 * n + 3]),
        crocoddyl.ResidualModelFrameTranslation(state, frame, target[2 * n:2 * n + 3], nu)),
        1.0)
    if spec['limits'] is not None:
        total.addCost('limits', limit_cost(state, spec, scale * weights[2 * n + 3:], nu), 1.0)
    if not terminal:
        total.addCost('u', crocoddyl.CostModelResidual(
            state, crocoddyl.ActivationModelWeightedQuad(scale * np.asarray(spec['R'])),
            crocoddyl.ResidualModelControl(state, target[-nu:])), 1.0)
    return total


def limit_cost(state: Any, spec: dict[str, Any], weights: np.ndarray, nu: int) -> Any:
    """The joint-limit features' squared hinges: a weighted quadratic barrier on ``[q; v]``.

    crocoddyl's weighted barrier scales the violation before squaring it,
    ``0.5 |w * (r - clamp(r, lb, ub))|^2``, so ``w`` is the square root of the weight: on
    the state residual ``x - 0`` that is the task's ``W c^2`` with
    ``c = hinge(q - b_up) - hinge(b_lo - q)`` (and the same for ``v``). Unbounded joints
    get finite stand-ins (crocoddyl's bounds take their midpoint).
    """
    limits = spec['limits']
    lower = np.concatenate([limits['lower'], -np.asarray(limits['speed'])])
    upper = np.concatenate([limits['upper'], limits['speed']])
    bounds = crocoddyl.ActivationBounds(np.clip(lower, -BIG, BIG), np.clip(upper, -BIG, BIG))
    return crocoddyl.CostModelResidual(
        state, crocoddyl.ActivationModelWeightedQuadraticBarrier(bounds, np.sqrt(weights)),
        crocoddyl.ResidualModelState(state, np.zeros(state.nx), nu))


def action(state: Any, costs: Any, dt: float, spec: dict[str, Any]) -> Any:
    """Free forward dynamics under ``costs``, Euler-integrated over ``dt``, inputs boxed."""
    dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(
        state, crocoddyl.ActuationModelFull(state), costs)
    lower, upper = np.asarray(spec['u_min'], float), np.asarray(spec['u_max'], float)
    dam.u_lb, dam.u_ub = lower, upper
    model = crocoddyl.IntegratedActionModelEuler(dam, dt)
    model.u_lb, model.u_ub = lower, upper
    return model


def problem(spec: dict[str, Any]) -> tuple[Any, Any]:
    """The shooting problem of the task and its Pinocchio model."""
    model = robot_model(spec)
    state = crocoddyl.StateMultibody(model)
    frame = model.getFrameId(spec['frame'])
    running = action(state, cost_sum(state, spec, frame, False), spec['dt'], spec)
    terminal = action(state, cost_sum(state, spec, frame, True), 0.0, spec)
    shooting = crocoddyl.ShootingProblem(np.asarray(spec['x0'], dtype=float),
                                         [running] * spec['horizon'], terminal)
    return shooting, model


def checks(spec: dict[str, Any], model: Any, shooting: Any) -> dict[str, float]:
    """Largest differences of this model from the project's at the exported check points."""
    n = model.nv
    data = model.createData()
    x0 = np.asarray(spec['x0'], dtype=float)
    pin.framesForwardKinematics(model, data, x0[:n])
    point = data.oMf[model.getFrameId(spec['frame'])].translation
    q_goal = np.asarray(spec['z_target'][:n], dtype=float)
    gravity = np.clip(pin.computeGeneralizedGravity(model, data, q_goal),
                      spec['u_min'], spec['u_max'])
    running = shooting.runningModels[0]
    step_data = running.createData()
    running.calc(step_data, x0, np.asarray(spec['us0'][0], dtype=float))
    want = spec['check']
    probe = want['cost']
    shooting_cost = shooting.calc([np.asarray(x, dtype=float) for x in probe['xs']],
                                  [np.asarray(u, dtype=float) for u in probe['us']])
    return {'cost_past_the_bounds_relative': float(abs(shooting_cost / probe['cost'] - 1.0)),
            'point_at_x0': float(np.abs(point - want['point_at_x0']).max()),
            'gravity_at_goal': float(np.abs(gravity - want['gravity_at_goal']).max()),
            'step_x0_u0': float(np.abs(step_data.xnext - want['step_x0_u0']).max())}


def solve(shooting: Any, us0: list[np.ndarray], max_iter: int) -> tuple[Any, bool, float]:
    """One BoxFDDP solve from the inputs ``us0`` and their rollout: solver, converged, seconds."""
    xs0 = shooting.rollout(us0)
    solver = crocoddyl.SolverBoxFDDP(shooting)
    start = time.perf_counter()
    converged = bool(solver.solve(xs0, us0, max_iter, True))
    return solver, converged, time.perf_counter() - start


def final_gains(solver: Any) -> float:
    """Recompute ``K`` at the solution with the least regularisation that works; that one.

    The project's iLQR returns the gains of one backward pass at its optimum without
    regularisation (raised tenfold from 1e-6 while ``Quu`` is not positive definite); this
    is the same for crocoddyl, whose own ``K`` carries the regularisation of its last
    iteration (up to 1e3 on the joint-limit hinges, which shrinks the gains).
    """
    for reg in [0.0] + [10.0 ** e for e in range(-6, 11)]:
        solver.preg = solver.dreg = reg
        try:
            solver.computeDirection(True)
        except RuntimeError:
            continue
        return reg
    raise SystemExit('no regularisation up to 1e10 gives a backward pass at the solution')


def report(spec: dict[str, Any], max_iter: int, repeats: int, init: str = '',
           recompute_gains: bool = False) -> dict[str, Any]:
    """The JSON of the module docstring; from the inputs ``us`` of the JSON file ``init``.

    ``recompute_gains``: the gains of :func:`final_gains` instead of crocoddyl's own.
    """
    shooting, model = problem(spec)
    start = spec['us0']
    if init:
        with open(init, encoding='utf-8') as f:
            start = json.load(f)['us']
    us0 = [np.clip(np.asarray(u, dtype=float), spec['u_min'], spec['u_max']) for u in start]
    runs = [solve(shooting, us0, max_iter) for _ in range(max(repeats, 1))]
    solver, converged, _ = runs[-1]
    iterations, regularisation = int(solver.iter), float(solver.preg)
    gains_reg = final_gains(solver) if recompute_gains else regularisation
    per_iter = [1e3 * seconds / max(int(s.iter), 1) for s, _, seconds in runs]
    xs, us, K = np.array(solver.xs), np.array(solver.us), np.array(solver.K)
    n = model.nv
    v_max = np.asarray(spec['v_max'], dtype=float)
    ratio = np.abs(us) / np.asarray(spec['u_max'], dtype=float)
    return {'solver': 'crocoddyl BoxFDDP', 'crocoddyl': crocoddyl.__version__,
            'pinocchio': pin.__version__, 'task': spec['task'], 'task_args': spec['task_args'],
            'horizon': spec['horizon'], 'dt': spec['dt'], 'start': init or 'task inputs',
            'cost': float(solver.cost),
            'iterations': iterations, 'converged': converged, 'stop': float(solver.stop),
            'regularisation': regularisation, 'gains': 'recomputed' if recompute_gains
            else 'crocoddyl', 'gains_regularisation': gains_reg,
            'max_iter': max_iter, 'repeats': len(runs), 'threads': int(shooting.nthreads),
            'ms_per_iter': float(np.median(per_iter)), 'ms_per_iter_min': float(min(per_iter)),
            'seconds': float(np.median([seconds for _, _, seconds in runs])),
            'max_u_over_u_max': ratio.max(axis=0).tolist(),
            'max_speed': float(np.abs(xs[:, n:]).max()),
            'steps_above_v_max': int(np.sum(np.any(np.abs(xs[1:, n:]) > v_max, axis=1))),
            'model_check': checks(spec, model, shooting),
            'xs': xs.tolist(), 'us': us.tolist(), 'K': K.tolist()}


def main(argv: list[str]) -> int:
    """``crocoddyl_ur5.py TASK_JSON [--max-iter N] [--repeats N] [--init PLAN] [...]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('task_json')
    parser.add_argument('--max-iter', type=int, default=500)
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--init', default='',
                        help='start from the inputs "us" of this JSON (e.g. the project\'s '
                             'iLQR plan, evaluate_peer.py --save-ilqr) instead of the task\'s')
    parser.add_argument('--recompute-gains', action='store_true',
                        help='gains of a backward pass at the solution with the least '
                             'regularisation (as the project\'s iLQR returns them)')
    args = parser.parse_args(argv)
    with open(args.task_json, encoding='utf-8') as f:
        spec = json.load(f)
    print(json.dumps(report(spec, args.max_iter, args.repeats, args.init,
                            args.recompute_gains), indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
