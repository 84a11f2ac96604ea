"""The closed loop on a robot's terms: sim time at 4x, namespaces, command formats.

Each test runs planner_node and simulator_node as processes on the test's own domain and
checks the pendulum upright from the states it hears.
"""
from __future__ import annotations

import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from interface_helpers import (
    PENDULUM_CONFIG,
    start_planner,
    start_simulator,
    upright_at_end,
    wait_log,
)
from sensor_msgs.msg import JointState

from i2c_ros.commands.demo import summarise

pytestmark = [pytest.mark.ros, pytest.mark.slow]
PLANNER = ('task:=pendulum', 'horizon:=100', 'replan_trigger:=state')
"""config/pendulum.yaml's planner, as parameters (a namespaced node does not match it)."""
SIMULATOR = ('task:=pendulum', 'process_noise:=0.0001', 'wait_for_planner:=true')


class Listener:
    """States (and simulator statuses) heard by the test, per namespace."""

    def __init__(self, ros, ns: str = '') -> None:
        self.states: list[JointState] = []
        self.status: dict[str, dict[str, str]] = {}
        ros.node.create_subscription(JointState, f'{ns}/state', self.states.append, 50)
        ros.node.create_subscription(DiagnosticArray, '/diagnostics', self._diag, 50)

    def _diag(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            self.status[f'{s.name}@{s.hardware_id}'] = {kv.key: kv.value for kv in s.values}

    def span(self) -> float:
        """Seconds of stamp time between the first and the last state."""
        if len(self.states) < 2:
            return 0.0
        a, b = self.states[0].header.stamp, self.states[-1].header.stamp
        return (b.sec - a.sec) + 1e-9 * (b.nanosec - a.nanosec)


def _closed_loop(ros, processes, tmp_path, scale: float, seconds: float = 8.0):
    """Run the pendulum config for ``seconds`` of plant time at ``scale``; the bag summary."""
    bag = tmp_path / f'x{scale:g}.mcap'
    sim_time = scale != 1.0
    # The timeouts are plant time: at `scale` they are scaled so that they allow the same
    # wall time as at 1x (the stamp rule refuses by them).
    timeouts = [f'state_timeout:={0.5 * scale}', f'max_state_age:={1.0 * scale}']
    planner = start_planner(processes, *(['use_sim_time:=true', *timeouts] if sim_time else []),
                            params_file=PENDULUM_CONFIG, name=f'planner{scale:g}')
    listen = Listener(ros)
    if sim_time:  # the planner refuses states until it has heard /clock: plant once ready
        wait_log(ros, processes, planner, 'ready')
    # else started beside the planner: it holds the plant until the planner is matched
    sim = start_simulator(processes, f'bag_path:={bag}', 'wait_for_planner:=true',
                          f'time_scale:={scale}', f'publish_clock:={str(sim_time).lower()}',
                          f'command_timeout:={0.5 * scale}',
                          params_file=PENDULUM_CONFIG, name=f'sim{scale:g}')
    wait_log(ros, processes, planner, 'ready')
    assert ros.spin_until(lambda: listen.states, 60.0), processes.log(sim)[-2000:]
    started = time.monotonic()
    assert ros.spin_until(lambda: listen.span() >= seconds, 4 * seconds / scale + 30)
    wall = time.monotonic() - started
    refusals = [line for line in processes.log(planner).splitlines() if 'refused a state' in line]
    assert processes.stop(sim) == 0 and processes.stop(planner) == 0
    return summarise('pendulum', seconds, bag), wall, listen, refusals


def test_sim_time_at_4x_reaches_the_result_of_real_time(ros, processes, tmp_path):
    real, real_wall, _, real_refusals = _closed_loop(ros, processes, tmp_path, 1.0)
    fast, fast_wall, heard, fast_refusals = _closed_loop(ros, processes, tmp_path, 4.0)
    print(f"1x: upright {real['upright']} at {real['time_to_upright_s']} s, cost "
          f"{real['cost']:.1f}, {real_wall:.1f} s wall, {real['replan_hz']} Hz replans; "
          f"4x: upright {fast['upright']} at {fast['time_to_upright_s']} s, cost "
          f"{fast['cost']:.1f}, {fast_wall:.1f} s wall, {fast['replan_hz']} Hz replans")
    assert fast_wall < 0.5 * real_wall  # 8 s of plant time in about 2 s
    stamps = [s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec for s in heard.states]
    assert 1.0 < stamps[0] and stamps[-1] < 60.0  # the plant's own time (from 1 s), not wall
    for run, refusals in ((real, real_refusals), (fast, fast_refusals)):
        assert run['upright'] is True and run['time_to_upright_s'] <= 5.0, (real, fast)
        assert run['rejected_messages'] == 0, refusals
    assert real['replan_hz'] > 15.0
    assert fast['replan_hz'] > 8.0  # per second of plant time (sim time in the bag); CPU-bound
    assert fast['time_to_upright_s'] == pytest.approx(real['time_to_upright_s'], abs=1.5)
    assert fast['cost'] == pytest.approx(real['cost'], rel=0.35)


def _status(listen: Listener, name: str, node: str) -> dict[str, str]:
    return listen.status.get(f'{name}@{node}', {})


def test_two_namespaced_pairs_on_one_domain_run_without_crosstalk(ros, processes, tmp_path):
    pairs = {'/robot1': '[3.14159, 0.0]', '/robot2': '[2.6, 0.5]'}
    listeners, commands, planners = {}, {}, []
    for ns, x0 in pairs.items():  # all four at once: each simulator waits for its planner
        listeners[ns] = Listener(ros, ns)
        commands[ns] = []
        ros.node.create_subscription(JointState, f'{ns}/command', commands[ns].append, 50)
        planners.append(start_planner(processes, *PLANNER, ns=ns, name=f'planner{ns[1:]}'))
        start_simulator(processes, *SIMULATOR, f'initial_state:={x0}',
                        f"bag_path:={tmp_path / (ns[1:] + '.mcap')}", ns=ns,
                        name=f'sim{ns[1:]}')
    for planner in planners:
        wait_log(ros, processes, planner, 'ready')
    assert ros.spin_until(lambda: all(len(v.states) > 150 for v in listeners.values()), 60)
    ros.spin_for(1.0)
    topics = {name for name, _ in ros.node.get_topic_names_and_types()}
    assert not topics & {'/state', '/command', '/plan', '/command_covariance'}, topics
    assert {'/robot1/state', '/robot2/plan', '/robot1/plan_markers'} <= topics
    for ns, listen in listeners.items():
        assert upright_at_end(listen.states), ns
        own = {(s.header.stamp.sec, s.header.stamp.nanosec) for s in listen.states}
        other = {(s.header.stamp.sec, s.header.stamp.nanosec)
                 for n, v in listeners.items() if n != ns for s in v.states}
        answered = [(c.header.stamp.sec, c.header.stamp.nanosec) for c in commands[ns]]
        heard = [a for a in answered if a >= min(own)]  # states the test heard too
        assert len(heard) > 100 and sum(a not in own for a in heard) <= 2
        assert not set(answered) & other
        planner = _status(listen, 'i2c_planner', f'{ns}/planner_node')
        simulator = [v for k, v in listen.status.items() if k.startswith('simulator@')]
        assert planner and planner['rejected_states'] == '0', listen.status.keys()
        assert simulator and all(v['rejected_commands'] == '0' for v in simulator)


@pytest.mark.parametrize(('fmt', 'remap'), [
    ('joint_state', ()),
    ('float64_array', ('command:=effort_controller/commands',)),
    ('joint_trajectory', ()),
])
def test_each_command_format_drives_the_pendulum_upright(ros, processes, tmp_path, fmt,
                                                         remap):
    planner = start_planner(processes, f'command_format:={fmt}', 'command_points:=3',
                            params_file=PENDULUM_CONFIG, remaps=remap)
    listen = Listener(ros)
    sim = start_simulator(processes, f'command_format:={fmt}', f"bag_path:={tmp_path / 'a.mcap'}",
                          'wait_for_planner:=true', params_file=PENDULUM_CONFIG, remaps=remap)
    wait_log(ros, processes, planner, 'ready')
    assert ros.spin_until(lambda: listen.span() >= 7.0, 60.0), processes.log(sim)[-2000:]
    assert upright_at_end(listen.states)
    status = [v for k, v in listen.status.items() if k.startswith('simulator@')]
    assert status and status[-1]['rejected_commands'] == '0'
    assert int(status[-1]['accepted_commands']) > 100
    topic = '/effort_controller/commands' if remap else '/command'
    types = dict(ros.node.get_topic_names_and_types())
    expected = {'joint_state': 'sensor_msgs/msg/JointState',
                'float64_array': 'std_msgs/msg/Float64MultiArray',
                'joint_trajectory': 'trajectory_msgs/msg/JointTrajectory'}[fmt]
    assert types[topic] == [expected]
    assert processes.stop(sim) == 0 and processes.stop(planner) == 0
    from i2c_ros.analysis.analyze import analyze_bag

    summary = analyze_bag(tmp_path / 'a.mcap').summary  # every format reads back
    assert summary['command_count'] > 100 and summary['cost'] is not None, summary
