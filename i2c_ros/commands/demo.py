"""``i2c-ros demo``: the closed loop, simulator and planner as two processes over DDS.

Starts ``planner_node`` (waits until it has warmed up) and ``simulator_node`` with the
shipped config (as the launch file does: :mod:`i2c_ros.ros.bringup`) on a private
``ROS_DOMAIN_ID`` with localhost-only discovery (a locked id,
:mod:`i2c_ros.ros.processes`), runs for the duration, stops both with SIGINT, reads the
recorded MCAP bag, writes the HTML report and the plots next to it and prints a summary
(a status line on stderr while the nodes start and run).

Latencies, over the whole run, named as everywhere (:mod:`i2c_ros.wire.names`):
``command_latency_ms_*`` is the planner's own measure, state received (the DDS receive
timestamp) -> command published; ``round_trip_ms_*`` is the bag's, state published by
the simulator -> command received by it (two DDS hops and both executors included).

The parameter file is ``--config``, else the shipped ``config/<task>.yaml``; a URDF task
without either gets defaults for URDF tasks, stated in one line and recorded in the
summary (:mod:`i2c_ros.commands.demo_config`).

``--goals FILE`` sends a sequence of goals to the planner while the loop runs (a YAML list
of timed ``goal_pose`` / ``goal_joints`` targets, :mod:`i2c_ros.commands.demo_goals`, e.g.
the shipped ``config/ur5_goals.yaml``); the summary then reports each goal (``goals``:
reached, time to reach, final position and orientation error) and the planner's
``goal_latency_ms_p99`` (a goal's arrival to the end of the first replan using it), in
place of the figures of the task's own target (:data:`TARGET_KEYS`).

``--control-source policy`` runs the simulator on the planner's ``policy`` topic instead
(executed at every plant step, docs/policy.md); the summary then adds the policy path's
figures (:mod:`i2c_ros.commands.demo_runs`). ``--control-source executor`` starts
``executor_node`` too, which executes the policy and commands the simulator (in
``control_source: command``); the summary adds the executor's latency and counters.
``--runs N`` repeats the run and reports the median of each figure, with the load average
and every run. ``--engine mujoco`` runs the simulator on MuJoCo (the simulator's ``engine``,
:mod:`i2c_ros.engines.plant`); the summary's ``engine`` and ``plant`` say which plant the bag
recorded.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any

from i2c_ros.analysis.limit_track import JOINT_LIMIT_VIOLATIONS, PLANNED_VIOLATION_MAX
from i2c_ros.analysis.result import Analysis
from i2c_ros.commands import CommandError, add_task_arguments
from i2c_ros.commands.demo_config import Setup, choose_setup
from i2c_ros.commands.demo_runs import executor_figures, median_of_runs, policy_figures
from i2c_ros.commands.demo_text import format_summary
from i2c_ros.engines.mujoco_import import mujoco
from i2c_ros.engines.plant import BUILTIN, ENGINES, MUJOCO
from i2c_ros.ros import bringup
from i2c_ros.ros.processes import ChildError, ChildProcesses, DomainLock, exited
from i2c_ros.wire import names

if TYPE_CHECKING:
    from i2c_ros.commands.demo_goals import GoalSchedule, TimedGoal
    from i2c_ros.ros.goal_publisher import GoalPublisher

HELP = 'run the closed-loop demo (planner + stochastic simulator over DDS) and summarise it'
READY_TIMEOUT_S = 300.0
STOP_SEQUENCE = ((signal.SIGINT, 15.0), (signal.SIGKILL, 5.0))
"""How the nodes are stopped: SIGINT (they finalise the bag), SIGKILL after 15 s."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``demo``."""
    add_task_arguments(parser, 'pendulum', 'pendulum; both nodes get it')
    parser.add_argument('--config', default=None, metavar='YAML',
                        help='parameter file of both nodes (default: the shipped '
                        'config/<task>.yaml; a URDF task without one gets defaults for '
                        'URDF tasks, stated in the output; another plugin task none)')
    parser.add_argument('--duration', type=float, default=10.0, help='seconds of closed loop')
    parser.add_argument('--bag', default=None, help='MCAP path (default bags/<task>-<UTC>.mcap)')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: a free one from 100-230, locked while '
                             'the demo runs)')
    parser.add_argument('--control-source',
                        choices=(*names.CONTROL_SOURCES, bringup.EXECUTOR_SOURCE),
                        default=names.CONTROL_SOURCE_COMMAND,
                        help="what drives the plant: the planner's commands (default), its "
                        'policy executed by the simulator at every step, or executor: its '
                        'policy executed by executor_node, whose commands the simulator holds')
    parser.add_argument('--engine', choices=ENGINES, default=BUILTIN,
                        help="the simulator's physics: builtin (the task's own dynamics) or "
                        'mujoco (the same robot in MuJoCo; needs the mujoco extra)')
    parser.add_argument('--runs', type=int, default=1,
                        help='run N times (bags numbered -run1, -run2, ...) and report the '
                        'median of each figure, the load average and every run')
    parser.add_argument('--goals', default=None, metavar='YAML',
                        help='goals to send while the loop runs: a list of {at: SECONDS, '
                        'position: [x, y, z], orientation: [x, y, z, w], frame_id: ...} '
                        '(orientation optional) or {at: SECONDS, joints: {NAME: VALUE}}, '
                        'e.g. config/ur5_goals.yaml; the summary reports each goal')
    parser.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                        help='extra parameter, e.g. planner_node:iterations_per_replan:=5')
    parser.add_argument('--no-report', action='store_true',
                        help='do not write the HTML report and plots next to the bag')
    parser.add_argument('--json', action='store_true', help='print one JSON object')


class Status:
    """A status line on stderr: redrawn in place on a terminal, else milestones only."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.tty = enabled and sys.stderr.isatty()
        self._last = ''

    def update(self, text: str) -> None:
        """Redraw the line (a terminal only)."""
        if self.tty and text != self._last:
            sys.stderr.write('\r\033[K' + text)
            sys.stderr.flush()
            self._last = text

    def done(self, text: str) -> None:
        """End the line with ``text`` (a milestone, printed everywhere)."""
        if self.enabled:
            sys.stderr.write(('\r\033[K' if self.tty else '') + text + '\n')
            sys.stderr.flush()
            self._last = ''

    def clear(self) -> None:
        """Remove the line (a terminal only)."""
        if self.tty:
            sys.stderr.write('\r\033[K')
            sys.stderr.flush()


def run_closed_loop(task: str, duration: float, bag: Path, domain_id: int,
                    params: list[str], log_dir: Path, config: Path | None = None,
                    task_args: str = '', status: Status | None = None,
                    goals: list[TimedGoal] | None = None, executor: bool = False
                    ) -> dict[str, int | None]:
    """Run both nodes; returns their exit codes. The bag is finalised on return.

    The nodes are those of :func:`i2c_ros.ros.bringup.node_specs` for the task, its
    parameter file ``config`` and ``bag``; ``params`` are ``NODE:NAME:=VALUE`` overrides.
    ``goals`` are sent at their times after the loop starts (:func:`_goal_schedule`).
    ``executor``: ``executor_node`` too, started after the planner
    (:func:`~i2c_ros.ros.bringup.executor_specs`).
    """
    status = status or Status(False)
    extra: dict[str, list[str]] = {names.PLANNER_NODE: [], names.SIMULATOR_NODE: [],
                                   names.EXECUTOR_NODE: []}
    for p in params:
        node, _, rest = p.partition(':')
        if node not in extra or ':=' not in rest:
            raise CommandError(f'bad --param {p!r}; use NODE:NAME:=VALUE')
        extra[node].append(rest)
    planner_spec, simulator_spec = bringup.node_specs(task, config, task_args=task_args,
                                                      bag_path=str(bag))
    executor_spec = None
    if executor:
        planner_spec, executor_spec, simulator_spec = bringup.executor_specs(
            planner_spec, simulator_spec, config)
    children = ChildProcesses(log_dir, env=bringup.environment(domain_id),
                              stop_sequence=STOP_SEQUENCE)
    publisher: GoalPublisher | None = None
    try:
        publisher = _goal_publisher(goals, domain_id)
        planner = bringup.start(children, planner_spec, extra[names.PLANNER_NODE])
        begun = time.monotonic()
        _wait_until_ready(children, planner, planner_spec, status,
                          'planner: loading the task, compiling and solving cold')
        status.done(f'planner ready after {time.monotonic() - begun:.1f} s')
        running = {names.PLANNER_NODE: planner}
        if executor_spec is not None:
            running[names.EXECUTOR_NODE] = bringup.start(children, executor_spec,
                                                         extra[names.EXECUTOR_NODE])
            _wait_until_ready(children, running[names.EXECUTOR_NODE], executor_spec, status,
                              'executor: loading the task')
        simulator = bringup.start(children, simulator_spec, extra[names.SIMULATOR_NODE])
        running[names.SIMULATOR_NODE] = simulator
        _wait_until_ready(children, simulator, simulator_spec, status,
                          'simulator: starting, waiting for the planner')
        schedule = None if publisher is None or not goals \
            else _matched_schedule(goals, publisher)
        status.done(f'closed loop running for {duration:g} s')
        start = time.monotonic()
        end = start + duration
        while time.monotonic() < end:
            for name, proc in running.items():
                if proc.poll() is not None:
                    raise CommandError(str(exited(name, proc, children.log_path(proc))))
            if schedule is not None:
                schedule.due(time.monotonic() - start)
            status.update(f'closed loop: {duration - (end - time.monotonic()):.0f} of '
                          f'{duration:g} s')
            time.sleep(0.02 if schedule is not None else 0.05)
    finally:
        if publisher is not None:
            publisher.close()
        status.update('stopping the nodes (the simulator finalises the bag)')
        codes = children.stop_all()
        status.done('nodes stopped')
    return codes


GOAL_MATCH_S = 10.0
"""How long the demo waits for the planner and the simulator to match its goal publishers."""


def _goal_publisher(goals: list[TimedGoal] | None, domain_id: int) -> GoalPublisher | None:
    """A publisher of goals in the nodes' domain (``None`` without goals).

    Made before the nodes start: DDS discovery has the planner's start-up to match it, and
    the simulator's recorder matches it before stepping (``wait_for_planner``).
    """
    if not goals:
        return None
    from i2c_ros.ros.goal_publisher import GoalPublisher

    return GoalPublisher(domain_id)


def _matched_schedule(goals: list[TimedGoal], publisher: GoalPublisher) -> GoalSchedule:
    """The schedule of ``goals``, once the planner and the simulator's recorder take them."""
    from i2c_ros.commands.demo_goals import GoalSchedule

    schedule = GoalSchedule(goals, publisher.publish)
    if not publisher.wait_matched(schedule.topics, 2, GOAL_MATCH_S):
        raise CommandError(f'the planner and the simulator did not subscribe to the goal '
                           f'topics {sorted(schedule.topics)} within {GOAL_MATCH_S:g} s')
    return schedule


def _wait_until_ready(children: ChildProcesses, proc: subprocess.Popen[bytes],
                      spec: bringup.NodeSpec, status: Status, doing: str) -> None:
    """Wait for a node to be up, ``doing`` on the status line; a CommandError if it exits."""
    try:
        bringup.wait_until_ready(children, proc, spec, READY_TIMEOUT_S,
                                 lambda waited: status.update(f'{doing} ({waited:.0f} s)'))
    except ChildError as err:
        raise CommandError(str(err)) from None


def summarise(task: str, duration: float, bag: Path, analysis: Analysis | None = None,
              task_args: str = '') -> dict[str, object]:
    """The demo's summary from the recorded bag (:mod:`i2c_ros.analysis.analyze`).

    Every figure it shares with ``i2c-ros analyze`` has the analysis's name and value
    (``engine`` and ``plant``: the plant the bag records, ``builtin`` if none).
    ``upright`` and ``time_to_upright_s`` only for tasks with an upright angle; ``reached``,
    ``final_position_error_m`` and ``time_to_target_s`` for tasks with a Cartesian target
    (:mod:`i2c_ros.analysis.outcome`); ``joint_limit_violations`` and
    ``planned_violation_max`` for tasks with position limits
    (:mod:`i2c_ros.analysis.limit_track`).
    """
    from i2c_ros import tasks
    from i2c_ros.analysis import outcome

    analysis = analysis or analyse(task, bag, task_args)
    s, series = analysis.summary, analysis.series
    policy = {**policy_figures(s), **executor_figures(s)}
    replan_hz = s.get('replan_hz')
    topics = {k.lstrip('/'): v for k, v in s.get('topics', {}).items()}
    simulator = s.get('simulator_status') or {}
    goal: dict[str, object] = {}
    if series.states.size:
        model = analysis.task or tasks.make(task, task_args or None)
        goal = outcome.goal_figures(model, series.state_t, series.states)
    if 'upright' in goal:
        goal['time_to_upright_s'] = s.get('time_to_upright_s')
    final = series.states[-1].tolist() if series.states.size else None
    limits = {key: s.get(key) for key in LIMIT_KEYS} \
        if s.get(LIMIT_KEYS[0]) is not None else {}
    return {
        'task': task, 'engine': s.get('engine', BUILTIN), 'plant': s.get('plant'),
        'control_source': policy.pop('control_source'),
        'duration_s': s.get('duration_s'), **goal, **limits, 'final_state': final,
        'cost': s.get('cost'),
        'replan_hz': replan_hz, 'solve_ms_p50': s.get('solve_ms_p50'),
        'solve_ms_p99': s.get('solve_ms_p99'),
        **{key: s.get(key) for key in LATENCIES},
        'states': topics.get(names.STATE_TOPIC, {}).get('count', 0),
        'commands': topics.get(names.COMMAND_TOPIC, {}).get('count', 0),
        'rejected_messages': int(s.get('rejected_states') or 0)
        + int(simulator.get(names.REJECTED_COMMANDS, 0) or 0)
        + int(simulator.get(names.REJECTED_POLICIES, 0) or 0),
        'overruns': s.get('overruns'), **policy, 'bag': str(bag),
    }


TARGET_KEYS = ('reached', 'final_position_error_m', 'max_position_error_last_s_m',
               'time_to_target_s')
"""The figures of the task's own target, left out of a summary with ``--goals``."""

LIMIT_KEYS = (JOINT_LIMIT_VIOLATIONS, PLANNED_VIOLATION_MAX)
"""The joint-limit figures of the analysis in the summary (tasks with position limits)."""

LATENCIES = (names.COMMAND_LATENCY_MS_P50, names.COMMAND_LATENCY_MS_P99,
             names.ROUND_TRIP_MS_P50, names.ROUND_TRIP_MS_P99)


def analyse(task: str, bag: Path, task_args: str = '') -> Analysis:
    """The analysis of the demo's bag with the task the user named (``--task``).

    The bag's recorded task is not made from the bag (opening a bag never runs code named
    in it); here the user named it on the command line.
    """
    from i2c_ros.analysis.analyze import analyze_bag

    return analyze_bag(bag, task_name=task, task_args=task_args)


def write_outputs(analysis: Analysis, bag: Path) -> dict[str, str]:
    """The HTML report ``<bag stem>.html`` and the plots ``<bag stem>-plots/`` next to it.

    And the animation ``<bag stem>.gif`` (:mod:`i2c_ros.analysis.animation`, shown in the
    report); a run it cannot animate is one line on stderr.
    """
    from i2c_ros.analysis.animation import write_beside
    from i2c_ros.analysis.plots import render, write_plots
    from i2c_ros.analysis.report import write_report

    pngs = render(analysis)
    plots = bag.with_name(bag.stem + '-plots')
    write_plots(analysis, plots, pngs)
    gif_path, gif = write_beside(analysis, bag.parent,
                                 warn=lambda line: print(f'i2c-ros demo: {line}',
                                                         file=sys.stderr))
    report = write_report(analysis, bag.with_suffix('.html'), pngs, gif)
    return {'report': str(report), 'plots': str(plots),
            **({'animation': str(gif_path)} if gif_path else {})}


def run(args: argparse.Namespace) -> int:
    """Run the demo (``--runs`` times) and print the summary (the median of the runs)."""
    if args.duration <= 0:
        raise ValueError('--duration must be positive')
    if args.runs < 1:
        raise ValueError('--runs must be at least 1')
    if args.engine == MUJOCO:
        mujoco()  # not installed: one line before a node starts
    from i2c_ros import tasks

    task = tasks.make(args.task, args.task_args or None)
    goals, task_args = None, args.task_args
    if args.goals:
        goals, task_args, task = _read_goals(args, task)
    setup = choose_setup(args.task, task, args.config, task_args)
    if setup.config is not None and not setup.config.is_file():
        raise CommandError(f'no parameter file {setup.config}')
    if setup.text:
        print(setup.note(args.task), file=sys.stderr, flush=True)
    stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    first = Path(args.bag or f'bags/{task.name}-{stamp}.mcap').resolve()
    bags = [first] if args.runs == 1 else [
        first.with_name(f'{first.stem}-run{i + 1}{first.suffix}') for i in range(args.runs)]
    for bag in bags:
        if bag.exists():
            raise CommandError(f'{bag} exists; choose another --bag')
    first.parent.mkdir(parents=True, exist_ok=True)
    results, load, ok = [], [os.getloadavg()[0]], True
    for bag in bags:
        result = _run_once(args, bag, setup, task_args, goals)
        results.append(result)
        load.append(os.getloadavg()[0])
        ok = ok and all(c == 0 for c in result['exit_codes'].values())
    result = results[0] if args.runs == 1 else median_of_runs(results, load)
    result.update(setup.record())
    if task_args != args.task_args:
        result['task_args'] = task_args
    if args.json:
        print(json.dumps(result))
    else:
        print(format_summary(result))
    return 0 if ok else 1


def _read_goals(args: argparse.Namespace, task: Any) -> tuple[list[TimedGoal], str, Any]:
    """The goals of ``--goals``, the task arguments they need and the task built with them.

    An orientation goal adds ``orientation_weight`` (:mod:`i2c_ros.commands.demo_goals`),
    said in one line; every goal is checked against the task before a node starts.
    """
    from i2c_ros import tasks
    from i2c_ros.commands.demo_goals import args_text, check_goals, orientation_args, read_goals

    goals = read_goals(args.goals)
    task_args = args.task_args
    changed = orientation_args(task, task_args, goals)
    if changed is not None:
        task_args = args_text(changed)
        print(f"demo: the goals ask for an orientation: task_args {task_args} "
              '(orientation_weight added)', file=sys.stderr, flush=True)
        task = tasks.make(args.task, task_args)
    check_goals(args.goals, task, goals, args.duration)
    return goals, task_args, task


def _run_once(args: argparse.Namespace, bag: Path, setup: Setup, task_args: str = '',
              goals: list[TimedGoal] | None = None) -> dict[str, Any]:
    """One closed-loop run into ``bag``: its summary (with the report and plots)."""
    log_dir = Path(tempfile.mkdtemp(prefix='i2c-ros-demo-'))
    status = Status(not args.json)
    with DomainLock(args.domain_id) as domain:
        status.done(f'demo: {args.task} for {args.duration:g} s on ROS_DOMAIN_ID '
                    f'{domain.domain_id} (node logs in {log_dir})')
        executor = args.control_source == bringup.EXECUTOR_SOURCE
        source = names.CONTROL_SOURCE_COMMAND if executor else args.control_source
        params = [*setup.params(),
                  f'{names.SIMULATOR_NODE}:{names.CONTROL_SOURCE}:={source}',
                  f'{names.SIMULATOR_NODE}:engine:={args.engine}',
                  *args.param]
        codes = run_closed_loop(args.task, args.duration, bag, domain.domain_id, params,
                                log_dir, setup.config, task_args, status, goals, executor)
    status.update('reading the bag')
    analysis = analyse(args.task, bag, task_args)
    result = summarise(args.task, args.duration, bag, analysis, task_args)
    if goals:
        from i2c_ros.commands.demo_goals import with_times

        s = analysis.summary
        for key in TARGET_KEYS:  # the task's own target: not the goals sent
            result.pop(key, None)
        result.update(goals=with_times(s.get('goals') or [], goals),
                      goals_refused=s.get('goals_refused'),
                      goal_latency_ms_p99=s.get('goal_latency_ms_p99'))
    if not args.no_report:
        status.update('writing the report and the plots')
        result.update(write_outputs(analysis, bag))
    status.clear()
    result['exit_codes'] = codes
    if all(c == 0 for c in codes.values()):
        shutil.rmtree(log_dir, ignore_errors=True)
    return result
