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
    recorded (not clipped). In ``control_source: policy``, the simulator's applied input
    (:mod:`~i2c_ros.analysis.policy_track`, which also defines the policy latency).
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
Round trip (``round_trip_ms_*``)
    A command's log time minus the log time of the state it answers (the recorded state
    whose stamp is the command's ``header.stamp``), in ms, over every command: the state
    published by the simulator -> the command received by it. Commands whose state is not
    in the bag are counted (``commands_without_recorded_state``) and left out.
Command latency (``command_latency_ms_*``)
    The planner's own measure, from its last status: state received -> command published,
    over every command of the run (:data:`i2c_ros.wire.names.COMMAND_LATENCY_MS_P50`).
Planner diagnostics
    The ``DiagnosticStatus`` named ``i2c_planner`` (or ending in ``i2c_planner``) with
    keys ``solve_ms``, ``iterations``, ``alpha``, ``expected_cost``, ``gate_inside``,
    ``replans``, ``overruns``, ``rejected_states``, ``state_age_ms``, ``task``; missing or
    malformed keys are skipped. The last statuses named ``simulator`` and ``i2c_planner`` are
    kept as they are (``simulator_status``, ``planner_status``). See
    :mod:`i2c_ros.analysis.diagnostics`; the names are those of :mod:`i2c_ros.wire.names`.

Modules: :mod:`~i2c_ros.analysis.stats`, :mod:`~i2c_ros.analysis.recorded` (parameters, the task),
:mod:`~i2c_ros.analysis.diagnostics`, :mod:`~i2c_ros.analysis.result` (the result types). Messages
are read with :mod:`i2c_ros.wire.decode` from ``mcap_ros2``'s decoding: no ROS package needed.
"""
from __future__ import annotations

import math
import os
from collections import OrderedDict
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from i2c_ros import tasks
from i2c_ros.analysis.diagnostics import DiagnosticsTrack
from i2c_ros.analysis.policy_track import PolicyTrack
from i2c_ros.analysis.recorded import (
    TaskFinder,
    named_safely,
    parse_positive,
    planner_parameters,
    simulator_parameters,
)
from i2c_ros.analysis.result import Analysis, Series
from i2c_ros.analysis.stats import Decimator, Reservoir, RunningStats, TopicStats
from i2c_ros.bag.reader import BagError, BagMessage, Warn, open_bag
from i2c_ros.tasks import Task
from i2c_ros.wire import names
from i2c_ros.wire.decode import (
    command_from_msg,
    covariance_from_msg,
    plan_states_from_msg,
    stamp_to_ns,
    state_from_msg,
)

UPRIGHT_THRESHOLD = 0.2
UPRIGHT_HOLD_S = 1.0
SATURATION_TOL = 1e-9


def wrap_angle(theta: float) -> float:
    """Wrap an angle to ``(-pi, pi]``."""
    w = math.fmod(theta + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


class Analyzer:
    """One-pass analysis of a run (see the module docstring for every definition).

    ``task_name`` forces the task (else it is found from the joint names of the first state
    or command, then the planner's diagnostics ``task`` key); ``dt`` overrides the task's
    step (else a recorded planner parameter ``dt``, else the task's own).
    """

    def __init__(self, task_name: str | None = None, dt: float | None = None,
                 max_points: int = 4000, max_plans: int = 6, reservoir_size: int = 100_000,
                 warn: Warn | None = None, task_args: str = '') -> None:
        self._finder = TaskFinder()
        self.task: Task | None = self._finder.get(task_name, task_args) if task_name else None
        self._task_warned = False
        self._recorded_task: str | None = None
        self._roles: dict[str, str] = {}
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
        self._cost = self._steps = 0.0
        self._bins: dict[int, float] = {}
        self._step_period = 1.0
        self._timebase_cache: tuple[float, float] | None = None
        self._states_before_command = self._stamp_repeats = 0
        self._period = Reservoir(reservoir_size)
        self._streak: float | None = None
        self.time_to_upright: float | None = None
        self._state_log: OrderedDict[int, int] = OrderedDict()
        self._states = Decimator(max_points)
        # commands
        self.command_stats = RunningStats()
        self._sat = 0
        self._sat_total = 0
        self._round_trip = Reservoir(reservoir_size)
        self._round_trip_stats = RunningStats()
        self._unmatched_commands = 0
        self._commands = Decimator(max_points)
        self.sigma_stats = RunningStats()
        self._sigmas = Decimator(max_points)
        # plans
        self.plan_count = 0
        self._plan_points = RunningStats()
        self._plans = Decimator(max_plans)
        self.diagnostics = DiagnosticsTrack(max_points, reservoir_size)
        self.policy = PolicyTrack(reservoir_size, lambda j: self._ensure_task(j, actuated=True))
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

    def _ensure_task(self, joints: Iterable[str], actuated: bool) -> Task | None:
        if self.task is None:
            self.task = self._finder.by_joints(joints, actuated)
            if self.task is None and not self._task_warned:
                self._task_warned = True
                recorded = (f'the recorded task {self._recorded_task!r} cannot be made here '
                            '(is its module on PYTHONPATH?) and ') if self._recorded_task \
                    else ''
                self._warn(f'{recorded}no built-in task has the joints '
                           f'{sorted(set(joints))}; pass --task for the cost and command '
                           'statistics')
        return self.task

    def add(self, m: BagMessage) -> None:
        """Take one message (call in log-time order)."""
        key = self._roles.get(m.key, m.key)
        stats = self.topics.get(m.topic)
        if stats is None:
            stats = self.topics[m.topic] = TopicStats(m.topic, m.schema_name)
        stats.add(m.log_time)
        if self.first_ns is None:
            self.first_ns = m.log_time
        self.last_ns = m.log_time if self.last_ns is None else max(self.last_ns, m.log_time)
        handler = {names.STATE_TOPIC: self._on_state, names.COMMAND_TOPIC: self._on_command,
                   names.COVARIANCE_TOPIC: self._on_covariance, names.PLAN_TOPIC: self._on_plan,
                   names.DIAGNOSTICS_TOPIC.lstrip('/'): self._on_diagnostics,
                   names.POLICY_TOPIC: self.policy.on_policy,
                   names.APPLIED_INPUT_TOPIC: self.policy.on_applied}.get(key)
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
        recorded = simulator_parameters(metadata).get(names.TOPIC_NAMES)
        if isinstance(recorded, dict):
            self._roles = {str(v).lstrip('/'): str(k) for k, v in recorded.items()}
        if self.task is None:
            for record in (simulator_parameters(metadata), planner_parameters(metadata)):
                name = record.get(names.TASK)
                if isinstance(name, str) and name:
                    if not named_safely(name) and self._recorded_task != name:
                        self._warn(f'task {name!r} of the bag is an import path: not imported')
                    self._recorded_task = name
                    self.task = self._finder.find(name, record.get('task_args', ''))
                    if self.task is not None:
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
        dt = self.dt_override or parse_positive(sim.get(names.TASK_DT)) or self.task.dt
        period = parse_positive(sim.get(names.STEP_PERIOD)) or dt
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
        task, u = self.task, self.policy.pending
        if u is None:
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
        msg = m.message
        task = self._ensure_task(msg.name, actuated=False)
        if task is None:
            return
        x = state_from_msg(task, msg)
        stamp = stamp_to_ns(msg.header.stamp)
        if self._first_stamp is None:
            self._first_stamp = stamp
        dt, self._step_period = self.timebase() or (task.dt, task.dt)
        t_plant = (stamp - self._first_stamp) / 1e9 * dt / self._step_period
        self._close_state(stamp)
        self.policy.pending = None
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
        """Take a command in any format: ``JointState``, ``Float64MultiArray``, trajectory.

        An array carries no names nor stamp: it needs the bag's recorded task and gives no
        latency.
        """
        msg = m.message
        names_ = getattr(msg, 'name', None) or getattr(msg, 'joint_names', None)
        task = self._ensure_task(names_, actuated=True) if names_ else self.task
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
        header = getattr(msg, 'header', None)
        stamp = stamp_to_ns(header.stamp) if header is not None else 0
        if stamp > 0:
            state_log = self._state_log.get(stamp)
            if state_log is None:
                self._unmatched_commands += 1
            else:
                trip = (m.log_time - state_log) / 1e6
                self._round_trip.add(trip)
                self._round_trip_stats.add(trip)
        if self._commands.offer():
            self._commands.keep((self._t(m.log_time), u))

    def _on_covariance(self, m: BagMessage) -> None:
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
        task = self.task
        if task is None:
            return
        states = plan_states_from_msg(task, m.message)
        self._plan_points.add(float(len(states)))
        self._plans.keep((self._t(m.log_time), states))

    # -- diagnostics -----------------------------------------------------------------
    def _on_diagnostics(self, m: BagMessage) -> None:
        self.diagnostics.add(self._t(m.log_time), m.message)
        task_name = self.diagnostics.planner_task
        if self.task is None and task_name in tasks.BUILTIN:
            self.task = self._finder.get(task_name)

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
            'upright_defined': bool(task is not None and task.upright_index is not None),
            'state_count': self.state_count,
            'state_period_ms_p50': self._period.percentile(50),
            'states_before_first_command': self._states_before_command,
            'repeated_state_stamps': self._stamp_repeats,
            'command_count': self.command_stats.n,
            'command_mean': cmd['mean'],
            'command_std': cmd['std'],
            'command_min': cmd['min'],
            'command_max': cmd['max'],
            'saturation_fraction': self._sat / self._sat_total if self._sat_total else None,
            names.ROUND_TRIP_MS_P50: self._round_trip.percentile(50),
            names.ROUND_TRIP_MS_P99: self._round_trip.percentile(99),
            'round_trip_ms_mean': self._round_trip_stats.scalar('mean'),
            'round_trip_ms_max': self._round_trip_stats.scalar('max'),
            'commands_without_recorded_state': self._unmatched_commands,
            'command_sigma_mean': self.sigma_stats.summary()['mean'],
            'plan_count': self.plan_count,
            'plan_points_mean': self._plan_points.scalar('mean'),
            **self.diagnostics.summary(),
            **self.policy.summary(),
            'planner_parameters': planner_parameters(self.metadata) or None,
            'simulator_parameters': simulator_parameters(self.metadata) or None,
            'warnings': [*reader_warnings, *self.warnings],
        }
        return Analysis(summary=summary, series=self._series(task, bins), task=task)

    def _series(self, task: Task | None, bins: list[tuple[int, float]]) -> Series:
        s = Series(cost_per_second=bins, round_trip_ms_sample=self._round_trip.values())
        if task is not None:
            s.describe(task)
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
        self.diagnostics.fill(s)
        return s


def analyze_bag(path: str | os.PathLike[str], task_name: str | None = None,
                dt: float | None = None, warn: Warn | None = None,
                progress: Callable[[int, int], None] | None = None,
                max_points: int = 4000, task_args: str = '') -> Analysis:
    """Read the bag at ``path`` once and analyse it; raises :class:`BagError` on bad input.

    ``task_name`` (with ``task_args``) forces the task: a built-in, a plugin or an import
    path; else the bag's recorded task, else the built-in with the states' joints.
    """
    reader = open_bag(path, on_warning=warn, progress=progress)
    analyzer = Analyzer(task_name=task_name, dt=dt, warn=warn, max_points=max_points,
                        task_args=task_args)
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


__all__ = ['SATURATION_TOL', 'UPRIGHT_HOLD_S', 'UPRIGHT_THRESHOLD', 'Analyzer', 'analyze_bag',
           'wrap_angle']
