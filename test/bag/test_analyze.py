"""Analysis numbers of third-party-written bags against independent computations."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from bagdata import DT_NS, STATE_DELAY_NS, T0_NS, Run, make_run, write_mcap

from i2c_ros import tasks
from i2c_ros.analysis.analyze import Analyzer, analyze_bag
from i2c_ros.analysis.stats import Decimator, Reservoir, RunningStats
from i2c_ros.bag.reader import BagMessage


def expected_cost(run: Run) -> float:
    """Running cost of every (state, held command) pair, each as a one-step Task.cost."""
    task = tasks.make('pendulum')
    goal = np.array([0.0, 0.0])  # phi_T(goal) = zT_target: no terminal cost
    xs = np.stack([np.stack([x, goal]) for x in run.xs])
    us = run.applied.reshape(-1, 1, 1)
    return float(task.cost(xs, us).sum())


def expected_upright(run: Run, scale: float = 1.0) -> float | None:
    th = np.angle(np.exp(1j * run.xs[:, 0]))
    up = np.abs(th) < 0.2
    t = scale * (run.stamps - run.stamps[0]) / 1e9
    for k in range(len(up)):
        if up[k] and (k == 0 or not up[k - 1]):
            e = k
            while e + 1 < len(up) and up[e + 1]:
                e += 1
            if t[e] - t[k] >= 1.0 or e == len(up) - 1:
                return float(t[k])
    return None


def test_numbers_match_independent_computation(run: Run, rosbags_bag) -> None:
    s = analyze_bag(rosbags_bag).summary
    n = run.n
    assert s['task'] == 'pendulum' and s['truncated'] is False
    counts = run.topic_counts()
    assert {k.lstrip('/'): v['count'] for k, v in s['topics'].items()} == counts
    assert s['topics']['/state']['rate_hz'] == pytest.approx(20.0)
    first, last = run.events[0][0], run.events[-1][0]
    assert s['duration_s'] == pytest.approx((last - first) / 1e9)
    assert s['cost'] == pytest.approx(expected_cost(run), rel=1e-9)
    assert s['cost_steps'] == pytest.approx(n)
    assert sum(b['cost'] for b in s['cost_per_second']) == pytest.approx(s['cost'], rel=1e-9)
    upright = expected_upright(run)
    assert upright is not None and s['time_to_upright_s'] == pytest.approx(upright)
    # Two latencies, two names: the bag's round trip (state logged -> command logged) and
    # the planner's own command latency over the run (its last status), never mixed up.
    trips = run.latency_ms - STATE_DELAY_NS / 1e6
    assert s['round_trip_ms_p50'] == pytest.approx(np.percentile(trips, 50))
    assert s['round_trip_ms_p99'] == pytest.approx(np.percentile(trips, 99))
    assert s['round_trip_ms_max'] == pytest.approx(trips.max())
    assert s['command_latency_ms_p50'] == pytest.approx(np.percentile(run.planner_ms, 50))
    assert s['command_latency_ms_p99'] == pytest.approx(np.percentile(run.planner_ms, 99))
    assert s['command_latency_ms_max'] == pytest.approx(run.planner_ms.max())
    sat = np.mean(np.abs(run.us) >= 2.0 - 1e-9)
    assert 0.1 < sat < 0.9
    assert s['saturation_fraction'] == pytest.approx(sat)
    assert s['command_mean'][0] == pytest.approx(run.us.mean())
    assert s['command_std'][0] == pytest.approx(run.us.std())
    assert s['command_min'][0] == pytest.approx(run.us.min())
    assert s['command_max'][0] == pytest.approx(run.us.max())
    assert s['solve_ms_p50'] == pytest.approx(np.percentile(run.solve_ms, 50))
    assert s['solve_ms_p99'] == pytest.approx(np.percentile(run.solve_ms, 99))
    assert s['gate_inside_fraction'] == pytest.approx(run.gate.mean())
    assert s['alpha_last'] == pytest.approx(run.alpha[-1])
    assert s['replans'] == n and s['overruns'] == (n - 1) // 50
    assert s['command_sigma_mean'][0] == pytest.approx(
        np.mean([math.sqrt(0.01 * (1 + k % 5)) for k in range(n)]))
    assert s['simulator_status'] == {'steps': str(20 * ((n - 1) // 20))}
    assert s['plan_count'] == counts['plan'] and s['plan_points_mean'] == 101
    assert s['warnings'] == []


def test_held_command_is_not_the_answer_to_the_same_state(run: Run) -> None:
    late = [k for k in range(run.n) if run.latency_ms[k] > 50]
    assert late, 'the synthetic run must contain late commands'
    for k in late:
        assert run.applied[k] != run.us[k] or run.us[k] == run.us[k - 1]


def test_mcap_writer_gives_the_same_analysis(rosbags_bag, mcap_bag) -> None:
    a = analyze_bag(rosbags_bag).summary
    b = analyze_bag(mcap_bag).summary
    assert b['planner_parameters'] == {'task': 'pendulum', 'horizon': 100, 'mode': 'expert',
                                       'iterations_per_replan': 3, 'alpha0': 0.01}
    for s in (a, b):
        s['topics'] = {k.lstrip('/'): v for k, v in s['topics'].items()}
        for key in ('bag', 'planner_parameters'):
            s.pop(key)
    assert a == b


def test_dt_override_weights_each_state_by_its_steps(run: Run, rosbags_bag) -> None:
    """At dt/2 every state but the last stands for two steps."""
    base = analyze_bag(rosbags_bag).summary
    half = analyze_bag(rosbags_bag, dt=0.025).summary
    task = tasks.make('pendulum')
    e = task.features(run.xs[-1:], run.applied[-1:].reshape(1, 1)) - task.z_target
    last = float(e[0] @ task.W @ e[0])
    assert half['cost'] == pytest.approx(2 * (base['cost'] - last) + last, rel=1e-9)
    assert half['cost_steps'] == pytest.approx(2 * (run.n - 1) + 1)


def test_recorded_simulator_time_base(tmp_path) -> None:
    """A simulator stepping every dt/2 of stamp time (time_scale 2): each state is 2 steps."""
    run = make_run(n=120, plan_every=10)
    sim = {'task': '"pendulum"', 'task_dt': '0.05', 'step_period': '0.025', 'seed': '0'}
    bag = write_mcap(run, tmp_path / 'fast.mcap', parameters={}, simulator=sim)
    s = analyze_bag(bag).summary
    assert s['dt_s'] == 0.05 and s['step_period_s'] == 0.025
    assert s['simulator_parameters']['task'] == 'pendulum'
    assert s['cost_steps'] == pytest.approx(2 * (run.n - 1) + 1)
    assert s['time_to_upright_s'] == pytest.approx(expected_upright(run, scale=2.0))


def _msg(topic: str, log_ns: int, obj: object, schema: str) -> BagMessage:
    return BagMessage(topic, schema, log_ns, log_ns, b'', 'cdr', lambda _data: obj, 'mem')


def _state(names: list[str], pos: list[float], vel: list[float], stamp_ns: int):
    stamp = SimpleNamespace(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    return SimpleNamespace(header=SimpleNamespace(stamp=stamp), name=names, position=pos,
                           velocity=vel, effort=[])


def _command(names: list[str], effort: list[float], stamp_ns: int):
    s = _state(names, [], [], stamp_ns)
    s.effort = effort
    return s


def test_time_to_upright_needs_one_second_or_the_end() -> None:
    a = Analyzer()
    # upright for 0.5 s at 1 s (too short), again from 3 s for 1.2 s: answer 3 s
    for k in range(100):
        t = k * 0.05
        up = 1.0 <= t < 1.5 or 3.0 <= t < 4.2
        stamp = T0_NS + k * DT_NS
        msg = _state(['pendulum'], [0.1 if up else 2.0], [0.0], stamp)
        a.add(_msg('/state', stamp, msg, 'sensor_msgs/msg/JointState'))
    assert a.finish().summary['time_to_upright_s'] == pytest.approx(3.0)
    b = Analyzer()
    for k in range(30):  # upright only in the last 0.25 s: stays through the end
        stamp = T0_NS + k * DT_NS
        msg = _state(['pendulum'], [2 * np.pi - 0.1 if k >= 25 else 3.0], [0.0], stamp)
        b.add(_msg('state', stamp, msg, 'sensor_msgs/msg/JointState'))
    assert b.finish().summary['time_to_upright_s'] == pytest.approx(25 * 0.05)


def test_cartpole_found_from_joint_names_and_irregular_spacing() -> None:
    task = tasks.make('cartpole')
    a = Analyzer()
    stamps = [0, 4_000_000, 12_000_000, 12_000_000, 16_000_000]  # one double step, one repeat
    xs = [np.array([0.1 * i, np.pi - 0.1 * i, 0.0, 0.2]) for i in range(5)]
    u = 1.5
    for i, (st, x) in enumerate(zip(stamps, xs, strict=True)):
        msg = _state(['pole', 'cart'], [x[1], x[0]], [x[3], x[2]], T0_NS + st)
        a.add(_msg('state', T0_NS + st + 10 * i, msg, 'sensor_msgs/msg/JointState'))
        if i == 0:
            cmd = _command(['cart'], [u], T0_NS + st)
            a.add(_msg('command', T0_NS + st + 5, cmd, 'sensor_msgs/msg/JointState'))
    s = a.finish().summary
    assert s['task'] == 'cartpole'
    c = [float((e := task.features(x[None], np.array([[u]]))[0] - task.z_target) @ task.W @ e)
         for x in xs]
    assert s['cost'] == pytest.approx(c[0] * 1 + c[1] * 2 + c[2] * 0 + c[3] * 1 + c[4])
    assert s['repeated_state_stamps'] == 1
    assert s['saturation_fraction'] == 0.0


def test_saturation_counts_both_limits_and_beyond() -> None:
    a = Analyzer(task_name='pendulum')
    for i, u in enumerate([2.0, -2.0, 2.5, 1.999999, 0.0, -1.9999999999]):
        cmd = _command(['pendulum'], [u], T0_NS)
        a.add(_msg('command', T0_NS + i, cmd, 'sensor_msgs/msg/JointState'))
    assert a.finish().summary['saturation_fraction'] == pytest.approx(4 / 6)


def test_bad_messages_are_skipped_with_a_warning() -> None:
    warnings: list[str] = []
    a = Analyzer(task_name='pendulum', warn=warnings.append)
    msg = _state(['elbow'], [0.0], [0.0], T0_NS)
    a.add(_msg('state', T0_NS, msg, 'sensor_msgs/msg/JointState'))
    s = a.finish().summary
    assert s['state_count'] == 0 and s['cost'] is None and len(warnings) == 1


def test_helpers() -> None:
    d = Decimator(10)
    for i in range(1000):
        if d.offer():
            d.keep(i)
    assert 5 <= len(d.items) <= 10
    steps = np.diff(d.items)
    assert (steps == steps[0]).all() and d.items[0] == 0
    r = Reservoir(size=100)
    for i in range(10_000):
        r.add(float(i))
    assert len(r.values()) == 100 and 1000 < r.percentile(50) < 9000
    rs = RunningStats()
    data = np.random.default_rng(1).normal(size=(500, 2))
    for row in data:
        rs.add(row)
    np.testing.assert_allclose(rs.mean, data.mean(0))
    np.testing.assert_allclose(rs.std, data.std(0))
