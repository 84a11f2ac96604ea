"""Speed benchmarks of the solver (method section 9: the authors' reference speed).

Figures, each the median over ``runs`` repetitions:

- milliseconds per EM iteration (``Solution.ms_per_iteration`` of a ``solve`` of
  ``iterations`` iterations, compiled path, mode expert) for the pendulum (H = 100) and
  the cartpole (H = 500) with cubature and linearisation, and the speed-up over the
  authors' numpy code (46 ms and 254 ms per cubature iteration);
- the warm-started replanning cycle of each shipped planner config
  (``config/<task>.yaml``): :class:`RecedingHorizon` built from its parameters, warmed up,
  then ``replan(x, stamp)`` with the stamp advanced by one replan period and ``x`` taken
  from a rollout of the current plan on the noisy plant, so that every replan is a real
  warm start with a shift;
- the time to compute one command (``Plan.act``), in microseconds;
- the URDF robots (:func:`robots`): the double pendulum and the UR5 reach, ms per
  iteration and their replanning cycles; the arms of :func:`arm_figures`, ms per iteration;
- scaling: ms per iteration against the horizon (pendulum, with a straight-line fit) and
  against the state dimension (linear-quadratic tasks, ``nu = nx / 2``).
"""
from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from i2c_ros.evaluation.machine import describe

if TYPE_CHECKING:
    from i2c_ros.planner.receding_horizon import RecedingHorizon, ReplanResult
    from i2c_ros.tasks import Task

AUTHORS_MS_PER_ITER = {'pendulum': 46.0, 'cartpole': 254.0}
ROBOT_FIGURES = (('double_pendulum', 'cubature', 100), ('ur5_reach', 'linearize', 100),
                 ('ur5_reach', 'cubature', 100))
ARM_FIGURES = (('panda', 'linearize', 50),)  # arms.ARMS: grippers locked
LIMITS = {'joint_limits': True}
"""``ur5_reach_limits_*``: the UR5 reach with its joint-limit features (position and
velocity hinges, docs/results/limits.md) and the smooth input bounds."""
LIMIT_BOUNDS = 'smooth'

HORIZONS = (50, 100, 200, 500, 1000, 2000)
STATE_DIMS = (2, 4, 8, 16, 32)
QUICK_HORIZONS = (50, 100, 200)
QUICK_STATE_DIMS = (2, 4, 8)
DIM_HORIZON = 100


@dataclass(frozen=True)
class Settings:
    """How much to measure: repetitions, EM iterations per timed solve, curve points."""

    runs: int = 20
    iterations: int = 20
    horizons: tuple[int, ...] = HORIZONS
    state_dims: tuple[int, ...] = STATE_DIMS
    curve_runs: int = 7
    act_calls: int = 2000

    @classmethod
    def quick(cls, runs: int = 3) -> Settings:
        """A few repetitions on small sizes (the test's smoke run)."""
        return cls(runs=runs, iterations=3, horizons=QUICK_HORIZONS,
                   state_dims=QUICK_STATE_DIMS, curve_runs=min(runs, 3), act_calls=200)


def median(values: Sequence[float]) -> float:
    """The median of a non-empty sequence."""
    return float(statistics.median(values))


def machine_info() -> dict[str, object]:
    """The machine, load, date and commit (:func:`.machine.describe`), and numba."""
    import numba

    from i2c_ros.numerics.jit import cache_location

    return {**describe(), 'numba': numba.__version__, 'numba_cache': cache_location()}


def ms_per_iteration(task: Task, inference: str, runs: int, iterations: int,
                     mode: str = 'expert', schedule: str = 'expert',
                     input_bounds: str = 'off') -> list[float]:
    """``Solution.ms_per_iteration`` of ``runs`` cold solves of ``iterations`` iterations.

    ``schedule='expert'``: one EM pass per iteration, the figure comparable with the
    authors' per-iteration time; the default cold-start schedule (``best``) runs three
    candidates and is timed separately (``cold_solve_ms``); ``input_bounds`` as the
    solver option (``off``: the task's).
    """
    from i2c_ros.solver.i2c import I2C

    solver = I2C(task, inference=inference, mode=mode, schedule=schedule,
                 input_bounds=input_bounds)
    solver.solve(iterations=1)
    return [solver.solve(iterations=iterations).ms_per_iteration for _ in range(runs)]


def planner_parameters(task: str) -> tuple[dict, dict]:
    """``planner_node`` and ``simulator_node`` parameters of the shipped config of ``task``."""
    import yaml

    from i2c_ros.ros.share import config_path

    with open(config_path(task), encoding='utf-8') as f:
        doc = yaml.safe_load(f)
    return (doc['planner_node']['ros__parameters'],
            doc.get('simulator_node', {}).get('ros__parameters', {}))


@dataclass
class OfflineLoop:
    """The shipped config of a task in closed loop without ROS (the node's replanning cycle).

    The plant (the task, or the task made with ``plant_args`` for a model mismatch) plus the
    simulator's process noise runs under the current plan for one replan period
    (:meth:`run_period`); the caller then replans from the state reached, stamped at that
    time.
    """

    task: Task
    plant: Task
    planner: RecedingHorizon
    warm: ReplanResult
    period_s: float
    steps: int
    dt_ns: int
    rng: np.random.Generator
    scale: float

    @classmethod
    def start(cls, task_name: str, seed: int = 0,
              plant_args: dict[str, object] | None = None) -> OfflineLoop:
        """Build the planner of the shipped config, warm it up and adopt stamp 0."""
        from i2c_ros import tasks
        from i2c_ros.planner.receding_horizon import RecedingHorizon

        params, sim = planner_parameters(task_name)
        task = tasks.make(params['task'])
        plant = tasks.make(params['task'], plant_args) if plant_args else task
        planner = RecedingHorizon(task, params)
        warm = planner.warm_up()
        period_s = 1.0 / float(params['replan_rate'])
        noise = float(sim.get('process_noise', 0.0))
        planner.adopt_origin(0)
        return cls(task, plant, planner, warm, period_s,
                   max(1, int(round(period_s / task.dt))), int(round(task.dt * 1e9)),
                   np.random.default_rng(seed), np.sqrt(noise) if noise > 0.0 else 0.0)

    def run_period(self, x: np.ndarray, stamp: int, record: list[np.ndarray] | None = None
                   ) -> tuple[np.ndarray, int]:
        """One replan period of the noisy plant under the current plan; ``(x, stamp)``."""
        for _ in range(self.steps):
            current = self.planner.plan
            assert current is not None
            u = current.act(x, stamp).u
            x = self.plant.dynamics(x[None], u[None])[0] \
                + self.scale * self.rng.standard_normal(self.task.nx)
            stamp += self.dt_ns
            if record is not None:
                record.append(x)
        return x, stamp


def replanning(task_name: str, runs: int, act_calls: int, seed: int = 0
               ) -> dict[str, object]:
    """Warm-started replanning cycles of the shipped config of ``task_name``.

    :class:`OfflineLoop`: ``runs`` timed warm replans (a failed replan is counted and the
    cold restart after it is not timed). Also the time of ``Plan.act`` on the last plan.
    """
    from i2c_ros.planner.receding_horizon import SolverError

    loop = OfflineLoop.start(task_name, seed)
    planner, task, warm, period_s = loop.planner, loop.task, loop.warm, loop.period_s
    x, stamp = np.asarray(task.x0, dtype=float), 0
    times: list[float] = []
    shifts: list[int] = []
    iterations = failures = 0
    while len(times) < runs and failures <= runs:
        x, stamp = loop.run_period(x, stamp)
        start = time.perf_counter()
        try:
            result = planner.replan(x, stamp)
        except SolverError:
            failures += 1
            continue
        elapsed = 1e3 * (time.perf_counter() - start)
        if not result.cold:
            times.append(elapsed)
            shifts.append(result.shift)
            iterations = result.iterations
    if not times:
        raise SolverError(f'{task_name}: every replan failed')
    plan = planner.plan
    assert plan is not None
    act = []
    for _ in range(act_calls):
        start = time.perf_counter()
        plan.act(x, stamp)
        act.append(1e6 * (time.perf_counter() - start))
    return {'task': task_name, 'replan_ms': median(times), 'replan_ms_max': max(times),
            'period_ms': 1e3 * period_s, 'iterations_per_replan': iterations,
            'horizon': planner.task.horizon, 'shift_steps': median(shifts),
            'warmup_ms': warm.solve_ms, 'warmup_iterations': warm.iterations,
            'act_us': median(act), 'runs': len(times), 'failed_replans': failures}


def robot_closed_loop(task_name: str, seconds: float = 6.0, seed: int = 0,
                      plant_args: dict[str, object] | None = None,
                      tolerance: float | None = None) -> dict[str, object]:
    """The shipped config of a robot task in closed loop without ROS (:class:`OfflineLoop`).

    ``plant_args`` change the plant, e.g. ``{'mass_scale': 1.1}`` for a model mismatch.
    Figures: the replan times; for a task with a Cartesian target the end-effector position
    error (:func:`i2c_ros.tasks.outcome.reach` with ``tolerance``, by default
    ``REACH_TOLERANCE_M``: ``final_position_error_m``; ``reached``: within through the
    last second; ``time_to_target_s``: from when on it stays within); ``upright``: every
    joint upright (:func:`i2c_ros.tasks.outcome.joints_upright`) through the last second
    (the double pendulum's two links), ``max_angle_last_second_rad`` the largest joint
    angle from upright in that second.
    """
    from i2c_ros.planner.receding_horizon import SolverError
    from i2c_ros.tasks import outcome

    loop = OfflineLoop.start(task_name, seed, plant_args)
    planner, task, warm, period_s = loop.planner, loop.task, loop.warm, loop.period_s
    x = np.asarray(task.x0, dtype=float)
    stamp, xs, times, failures = 0, [x], [], 0
    total = int(round(seconds / task.dt))
    while len(xs) <= total:
        x, stamp = loop.run_period(x, stamp, xs)
        start = time.perf_counter()
        try:
            planner.replan(x, stamp)
        except SolverError:
            failures += 1
            continue
        times.append(1e3 * (time.perf_counter() - start))
    X = np.array(xs[: total + 1])
    t = np.arange(len(X)) * task.dt
    out: dict[str, object] = {
        'task': task_name, 'seconds': seconds, 'replan_ms': median(times),
        'replan_ms_p95': float(np.percentile(times, 95)), 'replan_ms_max': max(times),
        'period_ms': 1e3 * period_s, 'replan_hz': 1e3 / median(times),
        'warmup_ms': warm.solve_ms, 'failed_replans': failures, 'plant_args': plant_args or {},
        'final_state': X[-1].tolist()}
    reach = outcome.reach(task, t, X, outcome.REACH_TOLERANCE_M if tolerance is None
                          else tolerance)
    if reach is not None:
        out.update(final_position_error_m=reach.final_error_m,
                   max_position_error_last_second_m=reach.max_error_last_s_m,
                   reached=reach.reached, time_to_target_s=reach.time_to_target_s)
    out['upright'] = outcome.held_to_end(t, outcome.joints_upright(task, X))
    angles = outcome.joint_angles_from_upright(task, X[outcome.last_second(t)])
    out['max_angle_last_second_rad'] = float(angles.max())
    return out


def linear_fit(xs: Sequence[float], ys: Sequence[float]) -> dict[str, float]:
    """Least-squares ``y = a + b x``: slope, intercept, ``R^2``, largest relative residual."""
    x = np.asarray(xs, dtype=float)
    y = np.asarray(ys, dtype=float)
    b, a = np.polyfit(x, y, 1)
    fit = a + b * x
    ss_res = float(np.sum((y - fit) ** 2))
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    return {'slope': float(b), 'intercept': float(a),
            'r2': 1.0 - ss_res / ss_tot if ss_tot > 0.0 else 1.0,
            'max_rel_deviation': float(np.max(np.abs(y - fit) / np.abs(y)))}


def horizon_curve(horizons: Sequence[int], runs: int, iterations: int) -> dict[str, object]:
    """Milliseconds per cubature iteration of the pendulum against the horizon, fitted."""
    from i2c_ros import tasks

    points = []
    for H in horizons:
        ms = median(ms_per_iteration(tasks.pendulum(horizon=int(H)), 'cubature', runs,
                                     iterations))
        points.append({'horizon': int(H), 'ms_per_iter': ms, 'us_per_step': 1e3 * ms / H})
    fit = linear_fit([p['horizon'] for p in points], [p['ms_per_iter'] for p in points])
    return {'task': 'pendulum', 'inference': 'cubature', 'points': points, 'fit': fit}


def linear_task(nx: int, horizon: int = DIM_HORIZON, seed: int = 0) -> Task:
    """A random, mildly unstable linear-quadratic task with ``nu = max(1, nx // 2)``."""
    from i2c_ros import tasks

    nu = max(1, nx // 2)
    rng = np.random.default_rng(seed)
    A = np.eye(nx) + 0.05 * rng.standard_normal((nx, nx))
    B = 0.1 * rng.standard_normal((nx, nu))
    return tasks.linear_quadratic(A, B, np.eye(nx), np.eye(nu), np.eye(nx), horizon=horizon,
                                  x0=np.ones(nx), input_prior_cov=1.0)


def dimension_curve(dims: Sequence[int], runs: int, iterations: int) -> dict[str, object]:
    """Milliseconds per cubature iteration against the state dimension (H fixed)."""
    points = []
    for nx in dims:
        task = linear_task(int(nx))
        ms = median(ms_per_iteration(task, 'cubature', runs, iterations))
        points.append({'nx': int(nx), 'nu': task.nu, 'n': task.nx + task.nu,
                       'ms_per_iter': ms})
    return {'task': 'linear_quadratic', 'inference': 'cubature', 'horizon': DIM_HORIZON,
            'points': points}


EXAMPLES_DIR = Path(__file__).resolve().parents[2] / 'examples'
USER_TASK = 'user_pendulum:make_task'


def user_task(runs: int, iterations: int, examples: Path = EXAMPLES_DIR) -> dict[str, object]:
    """The pendulum written as a user module (``examples/user_pendulum.py``), both paths.

    ``user_task_compiled_ms_per_iter``: its numba model through the compiled E-step;
    ``user_task_numpy_ms_per_iter``: its numpy functions through the plain path (fewer
    runs, as it is the slower path). Skipped, with the reason, outside a source tree.
    """
    from i2c_ros import tasks

    if not (examples / 'user_pendulum.py').is_file():
        return {'skipped': f'no {examples}/user_pendulum.py (not a source checkout)'}
    if str(examples) not in sys.path:
        sys.path.insert(0, str(examples))
    compiled = ms_per_iteration(tasks.make(USER_TASK), 'cubature', runs, iterations)
    plain = ms_per_iteration(tasks.make(USER_TASK, {'compiled': False}), 'cubature',
                             max(1, runs // 4), iterations)
    return {'task': USER_TASK, 'user_task_compiled_ms_per_iter': median(compiled),
            'user_task_numpy_ms_per_iter': median(plain)}


def robots(runs: int, iterations: int, act_calls: int) -> dict[str, object]:
    """The URDF robot tasks (Pinocchio models as C code), as the built-ins.

    ``<task>_<inference>_ms_per_iter`` at ``H = 100`` (mode expert, one EM pass per
    iteration, as the pendulum's key), ``..._best_ms_per_iter`` with the default cold-start
    schedule (three candidates), the example arms' keys (:func:`arm_figures`) and the
    replanning cycle of each shipped config. Skipped, with the reason, without Pinocchio.
    """
    from i2c_ros import tasks

    try:
        import pinocchio  # type: ignore[import-untyped]  # noqa: F401
    except ImportError as error:
        return {'skipped': f'no pinocchio ({error})'}
    out: dict[str, object] = {}
    for name, inference, H in ROBOT_FIGURES:
        task = tasks.make(name, horizon=H)
        out[f'{name}_{inference}_ms_per_iter'] = median(
            ms_per_iteration(task, inference, runs, iterations))
        out[f'{name}_{inference}_best_ms_per_iter'] = median(
            ms_per_iteration(task, inference, runs, iterations, schedule='best'))
    for inference in ('linearize', 'cubature'):
        task = tasks.make('ur5_reach', LIMITS, horizon=100)
        out[f'ur5_reach_limits_{inference}_ms_per_iter'] = median(
            ms_per_iteration(task, inference, runs, iterations, input_bounds=LIMIT_BOUNDS))
    out.update(arm_figures(runs, iterations))
    for name in ('double_pendulum', 'ur5_reach'):
        cycle = replanning(name, runs, act_calls)
        out[f'{name}_replan_ms'] = cycle['replan_ms']
        out[f'{name}_replanning'] = cycle
    return out


def arm_figures(runs: int, iterations: int) -> dict[str, object]:
    """``<arm>_reach_<inference>_ms_per_iter`` (``ARM_FIGURES``), as the UR5's key.

    :func:`~i2c_ros.tasks.robots.arms.arm_reach` at ``H`` (the panda: ``panda_joint1-7``
    planned, the fingers locked); ``arms_skipped`` without example-robot-data.
    """
    try:
        import example_robot_data  # type: ignore[import-untyped]  # noqa: F401
    except ImportError as error:
        return {'arms_skipped': f'no example-robot-data ({error})'}
    from i2c_ros.tasks.robots.arms import arm_reach

    out: dict[str, object] = {}
    for arm, inference, H in ARM_FIGURES:
        task = arm_reach(arm, horizon=H)
        out[f'{task.name}_{inference}_ms_per_iter'] = median(
            ms_per_iteration(task, inference, runs, iterations))
    return out


def mujoco_step_us(calls: int, seed: int = 0) -> float | None:
    """Median microseconds of one UR5 MuJoCo plant step from the reach's start.

    Every substep and the noise force (:mod:`i2c_ros.engines.mujoco_plant`); None without
    MuJoCo.
    """
    from i2c_ros.engines.mujoco_import import PlantError
    from i2c_ros.engines.mujoco_plant import mujoco_plant
    from i2c_ros.tasks import make

    task = make('ur5_reach')
    try:
        plant = mujoco_plant(task, seed=seed)
    except PlantError:
        return None
    x, u, times = task.x0.copy(), task.input_prior_mean[0], []
    for _ in range(max(1, calls)):
        start = time.perf_counter()
        x = plant.step(x, u)
        times.append(1e6 * (time.perf_counter() - start))
    return median(times)


def run(settings: Settings, progress: Callable[[str], None] | None = None
        ) -> dict[str, object]:
    """All benchmarks; a flat dict of the headline figures plus details."""
    from i2c_ros import tasks

    say = progress or (lambda text: None)
    result: dict[str, Any] = {}
    for name in ('pendulum', 'cartpole'):
        for inference in ('cubature', 'linearize'):
            say(f'{name} {inference}')
            values = ms_per_iteration(tasks.make(name), inference, settings.runs,
                                      settings.iterations)
            result[f'{name}_{inference}_ms_per_iter'] = median(values)
            result[f'{name}_{inference}_ms_per_iter_min'] = min(values)
        result[f'{name}_cubature_best_ms_per_iter'] = median(ms_per_iteration(
            tasks.make(name), 'cubature', max(1, settings.runs // 4), settings.iterations,
            schedule='best'))
        authors = AUTHORS_MS_PER_ITER[name]
        result[f'{name}_cubature_speedup_vs_authors'] = \
            authors / result[f'{name}_cubature_ms_per_iter']
    say('user task')
    user = user_task(settings.runs, settings.iterations)
    result['user_task'] = user
    for key in ('user_task_compiled_ms_per_iter', 'user_task_numpy_ms_per_iter'):
        if key in user:
            result[key] = user[key]
    replans = {}
    for name in ('pendulum', 'cartpole'):
        say(f'{name} replanning')
        replans[name] = replanning(name, settings.runs, settings.act_calls)
        result[f'{name}_replan_ms'] = replans[name]['replan_ms']
        result[f'{name}_act_us'] = replans[name]['act_us']
    result['act_us'] = max(result['pendulum_act_us'], result['cartpole_act_us'])
    result['replanning'] = replans
    say('robots (URDF)')
    robot = robots(settings.runs, settings.iterations, settings.act_calls)
    result['robots'] = robot
    result.update({k: v for k, v in robot.items() if k.endswith(('_ms_per_iter', '_replan_ms'))})
    step_us = mujoco_step_us(settings.act_calls)
    if step_us is not None:
        result['ur5_mujoco_step_us'] = step_us
    say('horizon curve')
    result['horizon_curve'] = horizon_curve(settings.horizons, settings.curve_runs,
                                            settings.iterations)
    say('state-dimension curve')
    result['dimension_curve'] = dimension_curve(settings.state_dims, settings.curve_runs,
                                                max(1, settings.iterations // 4))
    result['authors_ms_per_iter'] = dict(AUTHORS_MS_PER_ITER)
    result['settings'] = {'runs': settings.runs, 'iterations': settings.iterations,
                          'curve_runs': settings.curve_runs, 'mode': 'expert'}
    result['machine'] = machine_info()
    return result


