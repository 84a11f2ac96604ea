"""Closed-loop analysis of a recorded run, computed in one pass with bounded memory.

:class:`Analyzer` consumes :class:`~i2c_ros.bag.reader.BagMessage` objects in log-time order
and keeps only running statistics, fixed-size reservoirs, per-second bins and decimated
series for the plots (at most ``max_points`` samples per series; the stride doubles when a
series is full, so the kept samples stay evenly spread over the run). Nothing grows with
the number of messages except the per-second bins.

Times: *log time* is the recorder's receive time of a message; *stamp* is a message's
``header.stamp``. Rates, the duration, latencies and the diagnostics series use log time
(seconds since the first message of the bag). The cost and the time to upright use
*plant time*: state stamps since the first state, scaled by ``dt / period`` (see
:meth:`Analyzer.timebase`: ``dt`` is the task's step, ``period`` the stamp spacing of one
simulator step, from the recorded ``i2c_ros.simulator_parameters`` ``task_dt`` and
``step_period``; both default to the task's ``dt``, so plant time is stamp time when the
simulator runs in real time).

Definitions
-----------
Held command
    The command the plant holds while it steps from state ``x_k`` to ``x_{k+1}``: the last
    command logged before the next state ``x_{k+1}`` was logged (for the last state, the
    last command of the bag); zero before the first command. Commands are taken as
    recorded (not clipped).
Closed-loop cost ``J``
    ``J = sum_k w_k c(x_k, u_k)`` with the running cost of method section 1,
    ``c(x, u) = e' blkdiag(Q, R) e``, ``e = [phi(x); u] - z*`` (``Task.features``,
    ``Task.W``, ``Task.z_target``), ``u_k`` the held command of state ``x_k`` and
    ``w_k = (stamp_{k+1} - stamp_k) / period`` the number of plant steps of length ``dt``
    that the state stands for (``w = 1`` for the last state; ``w = 0`` for a repeated or
    out-of-order stamp). When a state is recorded every step every ``w_k`` is 1 and ``J``
    is the running part of ``Task.cost`` of the recorded trajectory. There is no terminal
    term: a closed-loop run has no horizon. ``cost_per_second`` holds the same sum over
    the states in each whole second of plant time; ``cost_steps`` is ``sum_k w_k``.
Time to upright
    With ``theta`` the task's upright coordinate (``Task.upright_index``) wrapped to
    ``(-pi, pi]``: the first plant time ``t`` (seconds since the first state) at which a
    run of consecutive states with ``|theta| < 0.2 rad`` starts that either lasts for at
    least 1 s (its last state at least 1 s after its first) or lasts to the end of the
    bag. ``None`` when no such run exists.
Saturation fraction
    The share of command components ``u_i`` with ``u_i >= u_max,i - 1e-9`` or
    ``u_i <= u_min,i + 1e-9`` (finite limits only).
Command latency
    A command's log time minus its ``header.stamp`` (the stamp of the state it answers),
    in ms. ``command_latency_from_state_log_ms_*`` uses the log time of that state instead
    of its stamp (both times from the recorder's clock).
Planner diagnostics
    The ``DiagnosticStatus`` named ``i2c_planner`` (or ending in ``i2c_planner``) with
    keys ``solve_ms``, ``iterations``, ``alpha``, ``expected_cost``, ``gate_inside``,
    ``replans``, ``overruns``, ``rejected_states``, ``state_age_ms``, ``task``; missing or
    malformed keys are skipped. The last statuses named ``simulator`` and ``i2c_planner`` are
    kept as they are (``simulator_status``, ``planner_status``).
"""
from __future__ import annotations

import json
import math
import os
import random
from collections import OrderedDict
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from i2c_ros import tasks
from i2c_ros.bag.reader import (
    PLANNER_PARAMETERS,
    SIMULATOR_PARAMETERS,
    BagError,
    BagMessage,
    open_bag,
)
from i2c_ros.tasks import Task

UPRIGHT_THRESHOLD = 0.2
UPRIGHT_HOLD_S = 1.0
SATURATION_TOL = 1e-9
PLANNER_STATUS = 'i2c_planner'
SIMULATOR_STATUS = 'simulator'
KNOWN_TOPICS = ('state', 'command', 'command_covariance', 'plan', 'diagnostics')
LEVEL_NAMES = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}

Warn = Callable[[str], None]


class RunningStats:
    """Count, mean, standard deviation, minimum and maximum of a vector stream (Welford)."""

    def __init__(self) -> None:
        self.n = 0
        self.mean: np.ndarray | None = None
        self._m2: np.ndarray | None = None
        self.min: np.ndarray | None = None
        self.max: np.ndarray | None = None

    def add(self, value: np.ndarray | float) -> None:
        """Add one sample (a scalar or a vector of fixed size)."""
        v = np.atleast_1d(np.asarray(value, dtype=float))
        if self.mean is not None and self.mean.shape != v.shape:
            raise ValueError(f'sample of shape {v.shape} in a stream of shape {self.mean.shape}')
        if self.mean is None:
            self.mean, self._m2 = np.zeros_like(v), np.zeros_like(v)
            self.min, self.max = v.copy(), v.copy()
        self.n += 1
        delta = v - self.mean
        self.mean = self.mean + delta / self.n
        self._m2 = self._m2 + delta * (v - self.mean)
        self.min = np.minimum(self.min, v)
        self.max = np.maximum(self.max, v)

    @property
    def std(self) -> np.ndarray | None:
        """Return the population standard deviation (``None`` before the first sample)."""
        if self._m2 is None or self.n == 0:
            return None
        return np.sqrt(self._m2 / self.n)

    def summary(self) -> dict[str, Any]:
        """Return ``{count, mean, std, min, max}`` as lists (``None`` when empty)."""
        def out(a: np.ndarray | None) -> list[float] | None:
            return None if a is None else [float(x) for x in a]

        return {'count': self.n, 'mean': out(self.mean), 'std': out(self.std),
                'min': out(self.min), 'max': out(self.max)}

    def scalar(self, what: str) -> float | None:
        """Return one statistic of a scalar stream (``mean``, ``std``, ``min``, ``max``)."""
        a = self.std if what == 'std' else getattr(self, what)
        return None if a is None else float(a[0])


class Reservoir:
    """A uniform random sample of fixed size of a scalar stream (exact while it fits)."""

    def __init__(self, size: int = 100_000, seed: int = 0) -> None:
        self.size = size
        self.seen = 0
        self._items: list[float] = []
        self._rng = random.Random(seed)

    def add(self, value: float) -> None:
        """Offer one value (Algorithm R)."""
        self.seen += 1
        if len(self._items) < self.size:
            self._items.append(value)
        else:
            j = self._rng.randrange(self.seen)
            if j < self.size:
                self._items[j] = value

    def values(self) -> np.ndarray:
        """Return the kept values."""
        return np.asarray(self._items, dtype=float)

    def percentile(self, q: float) -> float | None:
        """Return the ``q``-th percentile (numpy's linear rule) or ``None`` when empty."""
        if not self._items:
            return None
        return float(np.percentile(self.values(), q))


class Decimator:
    """Keep at most ``max_points`` evenly spaced samples of a stream of unknown length.

    Call :meth:`offer` once per sample; keep the sample (with :meth:`keep`) only when it
    returns ``True``. When full, every other kept sample is dropped and the stride doubles.
    """

    def __init__(self, max_points: int) -> None:
        self.max_points = max(2, int(max_points))
        self.stride = 1
        self.seen = 0
        self.items: list[Any] = []

    def offer(self) -> bool:
        """Count one sample; tell whether it should be kept."""
        keep = self.seen % self.stride == 0
        self.seen += 1
        return keep

    def keep(self, item: Any) -> None:
        """Store a sample that :meth:`offer` accepted."""
        self.items.append(item)
        if len(self.items) > self.max_points:
            self.items = self.items[::2]
            self.stride *= 2


@dataclass
class TopicStats:
    """Count and log-time span of one topic."""

    name: str
    schema_name: str
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None

    def add(self, log_time: int) -> None:
        """Count one message."""
        self.count += 1
        if self.first_ns is None or log_time < self.first_ns:
            self.first_ns = log_time
        if self.last_ns is None or log_time > self.last_ns:
            self.last_ns = log_time

    @property
    def rate_hz(self) -> float | None:
        """Return the mean rate ``(count - 1) / span`` (``None`` for fewer than 2 messages)."""
        if self.count < 2 or self.first_ns is None or self.last_ns is None:
            return None
        span = (self.last_ns - self.first_ns) / 1e9
        return (self.count - 1) / span if span > 0 else None


@dataclass
class Series:
    """Decimated series for plotting (times in log seconds since the bag's first message)."""

    nx: int = 0
    nu: int = 0
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    angle_index: int | None = None
    u_min: np.ndarray | None = None
    u_max: np.ndarray | None = None
    state_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    states: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    command_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    commands: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    sigma_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sigmas: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    plans: list[tuple[float, np.ndarray]] = field(default_factory=list)
    diag_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    solve_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    alpha: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gate_inside: np.ndarray = field(default_factory=lambda: np.zeros(0))
    solve_ms_sample: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cost_per_second: list[tuple[int, float]] = field(default_factory=list)


@dataclass
class Analysis:
    """The result: a JSON-ready :attr:`summary` and the :attr:`series` for the plots."""

    summary: dict[str, Any]
    series: Series

    def to_json(self, indent: int | None = None) -> str:
        """Return the summary as one JSON object (non-finite numbers become ``null``)."""
        return json.dumps(_finite(self.summary), indent=indent, default=str)


def _finite(value: Any) -> Any:
    """Replace NaN and infinities by ``None`` recursively (JSON has no such numbers)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def wrap_angle(theta: float) -> float:
    """Wrap an angle to ``(-pi, pi]``."""
    w = math.fmod(theta + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


def _stamp_ns(msg: Any) -> int:
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _parse_value(text: str) -> Any:
    """Parse a recorded parameter value (YAML or JSON text); keep the text if it fails."""
    try:
        import yaml

        return yaml.safe_load(text)
    except Exception:  # noqa: BLE001 - not YAML: the text itself is the value
        return text


def planner_parameters(metadata: dict[str, dict[str, str]]) -> dict[str, Any]:
    """Return the recorded planner parameters (name -> parsed value) of a bag's metadata."""
    return {k: _parse_value(v) for k, v in metadata.get(PLANNER_PARAMETERS, {}).items()}


def simulator_parameters(metadata: dict[str, dict[str, str]]) -> dict[str, Any]:
    """Return the recorded simulator parameters (name -> parsed value) of a bag's metadata."""
    return {k: _parse_value(v) for k, v in metadata.get(SIMULATOR_PARAMETERS, {}).items()}


def _positive(value: Any) -> float | None:
    v = _float(value)
    return v if v is not None and v > 0 else None


def _float(text: Any) -> float | None:
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _int(text: Any) -> int | None:
    v = _float(text)
    return None if v is None else int(v)


class _TaskFinder:
    """Find a built-in task by state joint names or command joint names."""

    def __init__(self) -> None:
        self._cache: dict[str, Task] = {}

    def get(self, name: str) -> Task:
        if name not in self._cache:
            self._cache[name] = tasks.make(name)
        return self._cache[name]

    def by_joints(self, names: Iterable[str], actuated: bool) -> Task | None:
        wanted = set(names)
        if not wanted:
            return None
        for name in ('pendulum', 'cartpole', *tasks.BUILTIN):
            task = self.get(name)
            joints = task.actuated_joints if actuated else task.joint_names
            if set(joints) == wanted:
                return task
        return None


_FINDER = _TaskFinder()


def task_for_joints(names: Iterable[str], actuated: bool) -> Task | None:
    """Return the built-in task whose (actuated) joints are exactly ``names``, else ``None``."""
    return _FINDER.by_joints(names, actuated)


class Analyzer:
    """One-pass analysis of a run (see the module docstring for every definition).

    ``task_name`` forces the task (else it is found from the joint names of the first state
    or command, then the planner's diagnostics ``task`` key); ``dt`` overrides the task's
    step (else a recorded planner parameter ``dt``, else the task's own).
    """

    def __init__(self, task_name: str | None = None, dt: float | None = None,
                 max_points: int = 4000, max_plans: int = 6, reservoir_size: int = 100_000,
                 warn: Warn | None = None) -> None:
        self._finder = _TaskFinder()
        self.task: Task | None = self._finder.get(task_name) if task_name else None
        self.forced_task = task_name is not None
        self.dt_override = dt
        if dt is not None and not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f'dt must be a positive number, got {dt!r}')
        self.warn = warn or (lambda _text: None)
        self.warnings: list[str] = []
        self.topics: dict[str, TopicStats] = {}
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.max_points = max_points
        self._bad: dict[str, int] = {}
        # states, cost and upright
        self.state_count = 0
        self._first_stamp: int | None = None
        self._pending: tuple[np.ndarray, int, float] | None = None
        self._held: np.ndarray | None = None
        self._cost = 0.0
        self._steps = 0.0
        self._bins: dict[int, float] = {}
        self._step_period = 1.0
        self._timebase_cache: tuple[float, float] | None = None
        self._states_before_command = 0
        self._stamp_repeats = 0
        self._period = Reservoir(reservoir_size)
        self._streak: float | None = None
        self.time_to_upright: float | None = None
        self._state_log: OrderedDict[int, int] = OrderedDict()
        self._states = Decimator(max_points)
        # commands
        self.command_stats = RunningStats()
        self._sat = 0
        self._sat_total = 0
        self._latency = Reservoir(reservoir_size)
        self._latency_stats = RunningStats()
        self._latency_log = Reservoir(reservoir_size)
        self._unmatched_commands = 0
        self._commands = Decimator(max_points)
        self.sigma_stats = RunningStats()
        self._sigmas = Decimator(max_points)
        # plans
        self.plan_count = 0
        self._plan_points = RunningStats()
        self._plans = Decimator(max_plans)
        # diagnostics
        self.diag_count = 0
        self._solve = Reservoir(reservoir_size)
        self._solve_stats = RunningStats()
        self._iterations = RunningStats()
        self._state_age = Reservoir(reservoir_size)
        self._alpha = RunningStats()
        self._alpha_last: float | None = None
        self._expected_cost_last: float | None = None
        self._gate = [0, 0]
        self._counters: dict[str, int] = {}
        self._levels: dict[str, int] = {}
        self._planner_task: str | None = None
        self._simulator: dict[str, str] | None = None
        self._planner: dict[str, str] | None = None
        self._diag = Decimator(max_points)
        self.metadata: dict[str, dict[str, str]] = {}

    # -- plumbing --------------------------------------------------------------------
    def _warn(self, text: str) -> None:
        self.warnings.append(text)
        self.warn(text)

    def _bad_message(self, topic: str, err: Exception) -> None:
        n = self._bad.get(topic, 0) + 1
        self._bad[topic] = n
        if n <= 3:
            self._warn(f'skipping a bad message on {topic}: {err}')

    def _t(self, log_time: int) -> float:
        return (log_time - (self.first_ns or log_time)) / 1e9

    def _ensure_task(self, names: Iterable[str], actuated: bool) -> Task | None:
        if self.task is None:
            self.task = self._finder.by_joints(names, actuated)
            if self.task is None:
                self._warn(f'no built-in task has the joints {sorted(set(names))}; '
                           'pass --task NAME for the cost and command statistics')
        return self.task

    def add(self, m: BagMessage) -> None:
        """Take one message (call in log-time order)."""
        key = m.key
        stats = self.topics.get(m.topic)
        if stats is None:
            stats = self.topics[m.topic] = TopicStats(m.topic, m.schema_name)
        stats.add(m.log_time)
        if self.first_ns is None:
            self.first_ns = m.log_time
        self.last_ns = m.log_time if self.last_ns is None else max(self.last_ns, m.log_time)
        handler = {'state': self._on_state, 'command': self._on_command,
                   'command_covariance': self._on_covariance, 'plan': self._on_plan,
                   'diagnostics': self._on_diagnostics}.get(key)
        if handler is None:
            return
        try:
            handler(m)
        except (BagError, ValueError, TypeError, AttributeError, IndexError) as err:
            self._bad_message(m.topic, err)

    def set_metadata(self, metadata: dict[str, dict[str, str]]) -> None:
        """Take the bag's metadata records (call before the messages; see :meth:`timebase`).

        A recorded ``task`` (simulator parameters, else planner parameters) sets the task
        unless ``task_name`` was given.
        """
        self.metadata = dict(metadata)
        self._timebase_cache = None
        if self.task is None:
            for record in (simulator_parameters(metadata), planner_parameters(metadata)):
                name = record.get('task')
                if isinstance(name, str) and name in tasks.BUILTIN:
                    self.task = self._finder.get(name)
                    break

    def timebase(self) -> tuple[float, float] | None:
        """Return ``(dt, period)``: the task's step and the stamp spacing of one plant step.

        ``dt``: the ``dt`` argument, else the recorded simulator parameter ``task_dt``, else
        the task's. ``period``: the recorded simulator parameter ``step_period`` (the
        simulator steps every ``dt / time_scale`` when not in real time), else ``dt``.
        ``None`` while the task is unknown.
        """
        if self._timebase_cache is not None:
            return self._timebase_cache
        if self.task is None:
            return None
        sim = simulator_parameters(self.metadata)
        dt = self.dt_override or _positive(sim.get('task_dt')) or self.task.dt
        period = _positive(sim.get('step_period')) or dt
        self._timebase_cache = (dt, period)
        return self._timebase_cache

    # -- states ----------------------------------------------------------------------
    def _running_cost(self, task: Task, x: np.ndarray, u: np.ndarray) -> float:
        e = task.features(x[None, :], u[None, :])[0] - task.z_target
        return float(e @ task.W @ e)

    def _close_state(self, next_stamp: int | None) -> None:
        """Score the pending state with the command held until the next state."""
        if self._pending is None or self.task is None:
            return
        x, stamp, t_plant = self._pending
        task = self.task
        u = self._held if self._held is not None else np.zeros(task.nu)
        c = self._running_cost(task, x, u)
        b = int(math.floor(t_plant))
        if next_stamp is None:
            weight = 1.0
        else:
            gap = (next_stamp - stamp) / 1e9
            if gap <= 0:
                self._stamp_repeats += 1
                return
            self._period.add(gap * 1e3)
            weight = gap / self._step_period
        self._cost += c * weight
        self._steps += weight
        self._bins[b] = self._bins.get(b, 0.0) + c * weight

    def _on_state(self, m: BagMessage) -> None:
        from i2c_ros.ros.conversions import state_from_msg

        msg = m.message
        task = self._ensure_task(msg.name, actuated=False)
        if task is None:
            return
        x = state_from_msg(task, msg)
        stamp = _stamp_ns(msg)
        if self._first_stamp is None:
            self._first_stamp = stamp
        dt, self._step_period = self.timebase() or (task.dt, task.dt)
        t_plant = (stamp - self._first_stamp) / 1e9 * dt / self._step_period
        self._close_state(stamp)
        if self._held is None:
            self._states_before_command += 1
        self._pending = (x, stamp, t_plant)
        self.state_count += 1
        self._state_log[stamp] = m.log_time
        if len(self._state_log) > 4096:
            self._state_log.popitem(last=False)
        if task.upright_index is not None:
            upright = abs(wrap_angle(float(x[task.upright_index]))) < UPRIGHT_THRESHOLD
            if not upright:
                self._streak = None
            else:
                if self._streak is None:
                    self._streak = t_plant
                if self.time_to_upright is None and t_plant - self._streak >= UPRIGHT_HOLD_S:
                    self.time_to_upright = self._streak
        if self._states.offer():
            self._states.keep((self._t(m.log_time), x))

    # -- commands --------------------------------------------------------------------
    def _on_command(self, m: BagMessage) -> None:
        from i2c_ros.ros.conversions import command_from_msg

        msg = m.message
        task = self._ensure_task(msg.name, actuated=True)
        if task is None:
            return
        u = command_from_msg(task, msg)
        self._held = u
        self.command_stats.add(u)
        for i, v in enumerate(u):
            self._sat_total += 1
            hi, lo = task.u_max[i], task.u_min[i]
            if (math.isfinite(hi) and v >= hi - SATURATION_TOL) or (
                    math.isfinite(lo) and v <= lo + SATURATION_TOL):
                self._sat += 1
        stamp = _stamp_ns(msg)
        if stamp > 0:
            lat = (m.log_time - stamp) / 1e6
            self._latency.add(lat)
            self._latency_stats.add(lat)
            state_log = self._state_log.get(stamp)
            if state_log is None:
                self._unmatched_commands += 1
            else:
                self._latency_log.add((m.log_time - state_log) / 1e6)
        if self._commands.offer():
            self._commands.keep((self._t(m.log_time), u))

    def _on_covariance(self, m: BagMessage) -> None:
        from i2c_ros.ros.conversions import covariance_from_msg

        msg = m.message
        if len(msg.layout.dim) >= 2:
            cov = covariance_from_msg(msg)
        else:
            n = int(round(math.sqrt(len(msg.data))))
            if n * n != len(msg.data) or n == 0:
                raise ValueError(f'covariance of {len(msg.data)} values without a layout')
            cov = np.asarray(msg.data, dtype=float).reshape(n, n)
        sigma = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        self.sigma_stats.add(sigma)
        if self._sigmas.offer():
            self._sigmas.keep((self._t(m.log_time), sigma))

    # -- plans -----------------------------------------------------------------------
    def _on_plan(self, m: BagMessage) -> None:
        self.plan_count += 1
        if not self._plans.offer():
            return
        msg = m.message
        task = self.task
        if task is None:
            return
        names = list(msg.joint_names)
        index = [names.index(j) for j in task.joint_names]
        rows = []
        for p in msg.points:
            pos, vel = list(p.positions), list(p.velocities)
            if len(pos) != len(names) or len(vel) != len(names):
                raise ValueError('plan point without a position and velocity per joint')
            rows.append([pos[i] for i in index] + [vel[i] for i in index])
        states = np.asarray(rows, dtype=float).reshape(-1, task.nx)
        self._plan_points.add(float(len(rows)))
        self._plans.keep((self._t(m.log_time), states))

    # -- diagnostics -----------------------------------------------------------------
    def _on_diagnostics(self, m: BagMessage) -> None:
        msg = m.message
        for status in msg.status:
            name = str(status.name)
            values = {str(kv.key): str(kv.value) for kv in status.values}
            if name == SIMULATOR_STATUS or name.endswith(': ' + SIMULATOR_STATUS):
                self._simulator = values
            if not (name == PLANNER_STATUS or name.endswith(PLANNER_STATUS)):
                continue
            self._planner = values
            self.diag_count += 1
            level = status.level
            level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
            label = LEVEL_NAMES.get(level, str(level))
            self._levels[label] = self._levels.get(label, 0) + 1
            solve = _float(values.get('solve_ms'))
            if solve is not None:
                self._solve.add(solve)
                self._solve_stats.add(solve)
            iterations = _float(values.get('iterations'))
            if iterations is not None:
                self._iterations.add(iterations)
            alpha = _float(values.get('alpha'))
            if alpha is not None:
                self._alpha.add(alpha)
                self._alpha_last = alpha
            expected = _float(values.get('expected_cost'))
            if expected is not None:
                self._expected_cost_last = expected
            gate_text = values.get('gate_inside', '').strip().lower()
            gate = {'true': 1.0, 'false': 0.0}.get(gate_text, math.nan)
            if not math.isnan(gate):
                self._gate[0] += int(gate)
                self._gate[1] += 1
            for key in ('replans', 'overruns', 'rejected_states'):
                v = _int(values.get(key))
                if v is not None:
                    self._counters[key] = v
            age = _float(values.get('state_age_ms'))
            if age is not None:
                self._state_age.add(age)
            task_name = values.get('task')
            if task_name:
                self._planner_task = task_name
                if self.task is None and task_name in tasks.BUILTIN:
                    self.task = self._finder.get(task_name)
            if self._diag.offer():
                self._diag.keep((self._t(m.log_time), math.nan if solve is None else solve,
                                 math.nan if alpha is None else alpha, gate))

    # -- result ----------------------------------------------------------------------
    def finish(self, bag: str = '', truncated: bool = False,
               reader_warnings: Iterable[str] = ()) -> Analysis:
        """Close the last state and return the :class:`Analysis`."""
        self._close_state(None)
        task = self.task
        base = self.timebase()
        dt, period = base if base is not None else (None, None)
        if self._streak is not None and self.time_to_upright is None:
            self.time_to_upright = self._streak
        cost = None
        bins: list[tuple[int, float]] = []
        steps = None
        if task is not None and self._steps > 0:
            cost, steps = self._cost, self._steps
            bins = sorted(self._bins.items())
        for topic, n in self._bad.items():
            if n > 3:
                self._warn(f'skipped {n} bad messages on {topic} in all')
        duration = None
        if self.first_ns is not None and self.last_ns is not None:
            duration = (self.last_ns - self.first_ns) / 1e9
        cmd = self.command_stats.summary()
        sat = self._sat / self._sat_total if self._sat_total else None
        gate_fraction = self._gate[0] / self._gate[1] if self._gate[1] else None
        params = planner_parameters(self.metadata)
        summary: dict[str, Any] = {
            'bag': bag,
            'task': task.name if task is not None else None,
            'dt_s': dt,
            'step_period_s': period,
            'truncated': bool(truncated),
            'duration_s': duration,
            'start_time_ns': self.first_ns,
            'end_time_ns': self.last_ns,
            'message_count': sum(t.count for t in self.topics.values()),
            'topics': {name: {'count': t.count, 'rate_hz': t.rate_hz, 'type': t.schema_name}
                       for name, t in sorted(self.topics.items())},
            'cost': cost,
            'cost_steps': steps,
            'cost_per_second': [{'t_s': b, 'cost': v} for b, v in bins],
            'time_to_upright_s': self.time_to_upright,
            'state_count': self.state_count,
            'state_period_ms_p50': self._period.percentile(50),
            'states_before_first_command': self._states_before_command,
            'repeated_state_stamps': self._stamp_repeats,
            'command_count': self.command_stats.n,
            'command_mean': cmd['mean'],
            'command_std': cmd['std'],
            'command_min': cmd['min'],
            'command_max': cmd['max'],
            'saturation_fraction': sat,
            'command_latency_ms_p50': self._latency.percentile(50),
            'command_latency_ms_p99': self._latency.percentile(99),
            'command_latency_ms_mean': self._latency_stats.scalar('mean'),
            'command_latency_ms_max': self._latency_stats.scalar('max'),
            'command_latency_from_state_log_ms_p50': self._latency_log.percentile(50),
            'command_latency_from_state_log_ms_p99': self._latency_log.percentile(99),
            'commands_without_recorded_state': self._unmatched_commands,
            'command_sigma_mean': self.sigma_stats.summary()['mean'],
            'plan_count': self.plan_count,
            'plan_points_mean': self._plan_points.scalar('mean'),
            'diagnostics_count': self.diag_count,
            'solve_ms_p50': self._solve.percentile(50),
            'solve_ms_p99': self._solve.percentile(99),
            'solve_ms_mean': self._solve_stats.scalar('mean'),
            'solve_ms_max': self._solve_stats.scalar('max'),
            'iterations_mean': self._iterations.scalar('mean'),
            'alpha_last': self._alpha_last,
            'alpha_min': self._alpha.scalar('min'),
            'alpha_max': self._alpha.scalar('max'),
            'expected_cost_last': self._expected_cost_last,
            'gate_inside_fraction': gate_fraction,
            'replans': self._counters.get('replans'),
            'overruns': self._counters.get('overruns'),
            'rejected_states': self._counters.get('rejected_states'),
            'state_age_ms_p50': self._state_age.percentile(50),
            'state_age_ms_p99': self._state_age.percentile(99),
            'diagnostics_levels': dict(sorted(self._levels.items())),
            'planner_task': self._planner_task,
            'simulator_status': self._simulator,
            'planner_status': self._planner,
            'planner_parameters': params or None,
            'simulator_parameters': simulator_parameters(self.metadata) or None,
            'warnings': [*reader_warnings, *self.warnings],
        }
        return Analysis(summary=summary, series=self._series(task, bins))

    def _series(self, task: Task | None, bins: list[tuple[int, float]]) -> Series:
        s = Series(cost_per_second=bins)
        if task is not None:
            s.nx, s.nu = task.nx, task.nu
            s.state_names = task.state_names or tuple(f'x{i}' for i in range(task.nx))
            s.input_names = tuple(f'u ({j})' for j in task.actuated_joints) or tuple(
                f'u{i}' for i in range(task.nu))
            s.angle_index = task.upright_index
            s.u_min, s.u_max = task.u_min, task.u_max
        if self._states.items:
            s.state_t = np.array([t for t, _ in self._states.items])
            s.states = np.stack([x for _, x in self._states.items])
        if self._commands.items:
            s.command_t = np.array([t for t, _ in self._commands.items])
            s.commands = np.stack([u for _, u in self._commands.items])
        if self._sigmas.items and all(len(v) == len(self._sigmas.items[0][1])
                                      for _, v in self._sigmas.items):
            s.sigma_t = np.array([t for t, _ in self._sigmas.items])
            s.sigmas = np.stack([v for _, v in self._sigmas.items])
        s.plans = list(self._plans.items)
        if self._diag.items:
            d = np.array(self._diag.items, dtype=float)
            s.diag_t, s.solve_ms, s.alpha, s.gate_inside = d[:, 0], d[:, 1], d[:, 2], d[:, 3]
        s.solve_ms_sample = self._solve.values()
        return s


def analyze_bag(path: str | os.PathLike[str], task_name: str | None = None,
                dt: float | None = None, warn: Warn | None = None,
                progress: Callable[[int, int], None] | None = None,
                max_points: int = 4000) -> Analysis:
    """Read the bag at ``path`` once and analyse it; raises :class:`BagError` on bad input."""
    reader = open_bag(path, on_warning=warn, progress=progress)
    analyzer = Analyzer(task_name=task_name, dt=dt, warn=warn, max_points=max_points)
    analyzer.set_metadata(reader.read_metadata())
    for message in reader.messages():
        analyzer.add(message)
    analyzer.set_metadata({**analyzer.metadata, **reader.metadata})
    if reader.message_count == 0:
        text = f'{path}: the bag holds no messages'
        reader.warnings.append(text)
        if warn is not None:
            warn(text)
    return analyzer.finish(bag=str(path), truncated=reader.truncated,
                           reader_warnings=reader.warnings)


__all__ = ['KNOWN_TOPICS', 'PLANNER_STATUS', 'SATURATION_TOL', 'UPRIGHT_HOLD_S',
           'UPRIGHT_THRESHOLD', 'Analysis', 'Analyzer', 'Decimator', 'Reservoir',
           'RunningStats', 'Series', 'analyze_bag', 'planner_parameters', 'simulator_parameters',
           'task_for_joints',
           'wrap_angle']
