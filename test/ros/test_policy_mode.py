"""The policy path over real rclpy and DDS: the planner's ``policy`` topic, the simulator's
``control_source: policy``, and the planner's real-time control thread."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from interface_helpers import PENDULUM_CONFIG, start_planner, start_simulator, wait_log
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64MultiArray

from i2c_ros import tasks
from i2c_ros.execution.executor import OK, Executor
from i2c_ros.ros.conversions import policy_to_msg
from i2c_ros.ros.qos import POLICY_QOS
from i2c_ros.wire.decode import command_from_msg, stamp_to_ns, state_from_msg
from i2c_ros.wire.policy_message import PolicyMessage, decode_msg, encode

pytestmark = pytest.mark.ros

PENDULUM = tasks.pendulum()


def _bag(path: Path) -> tuple[list[tuple[str, int, object]], dict[str, dict[str, str]]]:
    """Every message as ``(topic, log_time, decoded)`` in log-time order, and the metadata."""
    out = []
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            out.append((channel.topic, message.log_time, decoded))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return out, metadata


def _fifo_threads(pid: int) -> list[int]:
    """Thread ids of ``pid`` under SCHED_FIFO (``/proc/<pid>/task/<tid>/stat`` field 41)."""
    found = []
    for stat in Path(f'/proc/{pid}/task').glob('*/stat'):
        fields = stat.read_text().rsplit(')', 1)[1].split()
        if int(fields[41 - 3]) == 1:
            found.append(int(stat.parent.name))
    return found


def test_the_simulator_executes_the_planners_own_controller(ros, processes, tmp_path):
    """The policy round-trips through the decoder; the simulator's applied input equals the
    executor on the decoded policy (1e-9) and the planner's own command for that state."""
    received: list[PolicyMessage] = []
    ros.node.create_subscription(Float64MultiArray, 'policy',
                                 lambda m: received.append(decode_msg(m)), POLICY_QOS)
    # Two replans a second: most states are answered by the planner from the same plan that
    # the simulator holds as a policy, so the two inputs can be compared state by state.
    planner = start_planner(processes, 'replan_trigger:=timer', 'replan_rate:=2.0',
                            params_file=PENDULUM_CONFIG)
    wait_log(ros, processes, planner, 'ready')
    bag = tmp_path / 'policy.mcap'
    sim = start_simulator(processes, 'wait_for_planner:=true', f'bag_path:={bag}',
                          'control_source:=policy', 'policy_timeout:=1.0',
                          'record_plans_every:=1', params_file=PENDULUM_CONFIG)
    wait_log(ros, processes, sim, 'planner matched')
    ros.spin_for(3.0)
    assert processes.stop(sim) == 0
    assert 'control thread: SCHED_FIFO priority 50' in processes.log(planner)
    assert _fifo_threads(planner.pid), 'no thread of the planner runs SCHED_FIFO'
    assert processes.stop(planner) == 0

    messages, metadata = _bag(bag)
    recorded = [decode_msg(d) for t, _, d in messages if t == '/policy']
    assert len(received) >= 3 and len(recorded) >= 3
    for mine in received:  # what the test heard is what the simulator recorded, exactly
        assert any(mine.equals(theirs) for theirs in recorded)
    states = {stamp_to_ns(d.header.stamp): state_from_msg(PENDULUM, d)
              for t, _, d in messages if t == '/state'}
    for p in recorded:
        # the default policy_steps: 4 ceil(0.5 s / 0.05 s) + 4; float32 rows by default
        assert (p.nx, p.nu, p.steps, p.dt_ns, p.dtype) == (2, 1, 44, 50_000_000, 'float32')
        assert p.expert and p.gate_mean is not None
        assert p.origin_ns in states  # solved from a state the simulator published
    commands = {stamp_to_ns(d.header.stamp): command_from_msg(PENDULUM, d)
                for t, _, d in messages if t == '/command'}
    summary = {k: json.loads(v) for k, v in metadata['i2c_ros.simulator_summary'].items()}

    # Replay the simulator's executor from the bag: the policies in the order it took them.
    ex = Executor(2, 1, policy_timeout=1.0, future_tolerance=0.02)
    applied = same_as_planner = with_policy = caught_up = 0
    for topic, log_time, d in messages:
        if topic == '/policy':
            ex.update(decode_msg(d), log_time)
        elif topic == '/applied_input':
            stamp = stamp_to_ns(d.header.stamp)
            applied += 1
            if applied > 1 and stamp not in states:  # a late tick's catch-up step: its
                caught_up += 1                      # state was not published
                continue
            u = command_from_msg(PENDULUM, d)
            x = states.get(stamp, PENDULUM.x0)  # the initial state is not published
            want = ex.command(x, stamp)
            np.testing.assert_allclose(u, want.u, rtol=0, atol=1e-9)
            if want.status == OK and stamp in commands:
                with_policy += 1
                # the planner's float64 policy against its float32 message: to that rounding
                same_as_planner += bool(np.max(np.abs(commands[stamp] - u)) <= 1e-5)
    assert applied == summary['steps'] >= 50 and caught_up == summary['catch_up_steps']
    assert with_policy >= 40
    assert same_as_planner >= 0.8 * with_policy, (same_as_planner, with_policy)
    assert summary['rejected_policies'] == 0 and summary['control_source'] == 'policy'
    assert summary['policy_step_us'] > 0


def _pendulum_policy(origin_ns: int, k: float, steps: int = 100) -> PolicyMessage:
    """A hand-made pendulum policy ``u = k`` (no gain, no gate) from ``origin_ns``."""
    z = np.zeros((steps, 1, 1))
    return PolicyMessage(origin_ns=origin_ns, dt_ns=50_000_000, k=np.full((steps, 1), k),
                         K=np.zeros((steps, 1, 2)), mx=np.zeros((steps, 2)), Sigma=z,
                         mu=np.zeros((steps, 1)), Su=z, u_min=PENDULUM.u_min,
                         u_max=PENDULUM.u_max)


def _set(ros, client, *params: Parameter) -> list[tuple[bool, str]]:
    future = client.set_parameters(list(params))
    assert ros.spin_until(future.done, 10.0)
    return [(r.successful, r.reason) for r in future.result().results]


def test_control_source_validation_stale_and_refused_policies(ros, processes, tmp_path):
    bag = tmp_path / 'stale.mcap'
    sim = start_simulator(processes, f'bag_path:={bag}', 'process_noise:=0.0',
                          'policy_timeout:=0.3', 'record_plans_every:=2')
    pub = ros.node.create_publisher(Float64MultiArray, 'policy', POLICY_QOS)
    client = AsyncParameterClient(ros.node, 'simulator_node')
    assert client.wait_for_services(30.0) and ros.spin_until(
        lambda: pub.get_subscription_count() > 0, 30.0)
    refused = _set(ros, client, Parameter('control_source', value='plan'))
    assert refused[0][0] is False and 'command, policy' in refused[0][1]
    assert _set(ros, client, Parameter('policy_timeout', value=-1.0))[0][0] is False
    assert _set(ros, client, Parameter('control_source', value='policy')) == [(True, '')]
    ros.spin_for(0.3)
    now = time.time_ns()
    pub.publish(policy_to_msg(encode(_pendulum_policy(now, 0.7))))
    ros.spin_for(0.1)
    bad = policy_to_msg(encode(_pendulum_policy(time.time_ns(), -0.7)))
    bad.layout.data_offset += 1
    pub.publish(bad)  # garbled: refused, the held policy stays
    pub.publish(policy_to_msg(encode(_pendulum_policy(time.time_ns() + 10**9, -0.7))))
    ros.spin_for(0.8)  # the policy goes stale 0.3 s after its start
    assert processes.stop(sim, signal.SIGTERM) == 0

    messages, metadata = _bag(bag)
    summary = {k: json.loads(v) for k, v in metadata['i2c_ros.simulator_summary'].items()}
    applied = [(stamp_to_ns(d.header.stamp), d.effort[0]) for t, _, d in messages
               if t == '/applied_input']
    fresh = [u for s, u in applied if now <= s <= now + 250_000_000]
    stale = [u for s, u in applied if s > now + 350_000_000]
    before = [u for s, u in applied if s < now - 60_000_000]
    assert len(fresh) >= 3 and all(u == 0.7 for u in fresh), applied
    assert len(stale) >= 5 and all(u == 0.0 for u in stale), applied
    assert before and all(u == 0.0 for u in before)  # no policy yet: zero effort
    assert summary['rejected_policies'] == 2 and summary['accepted_policies'] == 1
    assert summary['policy_timeouts'] == 1
    assert summary['policy_stale_steps'] >= len(stale) + len(before)
    assert 'refused a policy (1 so far): data_offset' in processes.log(sim)
    assert len([t for t, *_ in messages if t == '/policy']) == 2  # the 1st and 3rd received
    assert summary['received'] == {'/plan': 0, '/policy': 3}


@pytest.mark.startup
def test_a_bad_control_source_at_start_up_is_one_fatal_line(processes):
    proc = start_simulator(processes, 'control_source:=plan', "bag_path:=''", name='bad')
    assert proc.wait(timeout=60) == 1
    log = processes.log(proc)
    assert 'control_source must be one of command, policy' in log and 'Traceback' not in log


@pytest.mark.slow
def test_demo_runs_the_cartpole_upright_in_policy_mode(tmp_path, ros_domain_id):
    bag = tmp_path / 'cartpole.mcap'
    out = subprocess.run(
        [sys.executable, '-m', 'i2c_ros.cli', 'demo', '--task', 'cartpole', '--duration', '4',
         '--control-source', 'policy', '--bag', str(bag), '--domain-id', str(ros_domain_id),
         '--json'], capture_output=True, text=True, timeout=400)
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout)
    assert result['control_source'] == 'policy' and result['upright'] is True
    assert result['policies'] > 5 and result['applied_inputs'] > 500  # one policy in 10
    assert result['rejected_messages'] == 0 and result['policy_stale_steps'] < 20
    assert 0 < result['policy_step_us_p50'] < 5000 and result['policy_latency_ms_p50'] > 0
