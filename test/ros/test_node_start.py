"""Both nodes as a user starts them: ``--help``, start-up errors, integers for doubles.

Start-up errors are one ``[FATAL]`` line and exit code 1 (no traceback, no other error
line); ``--help`` lists every parameter the node declares and exits 0 without
``rclpy.init``; an integer is taken for a double parameter at start-up and through the
parameter services. Nodes run over real rclpy (subprocesses on the test's domain; the
declaration check builds the nodes in this process).
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters

from i2c_ros.ros.parameter_help import ENTRIES
from i2c_ros.wire.names import is_ros_parameter

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[2]
EXAMPLES = str(REPO / 'examples')
NODES = {'planner_node': 'i2c_ros.ros.planner_node',
         'simulator_node': 'i2c_ros.ros.simulator_node',
         'executor_node': 'i2c_ros.ros.executor_node'}


def _run_help(module: str, flag: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, 'PYTHONPATH': str(REPO), 'ROS_DOMAIN_ID': 'not-a-domain'}
    return subprocess.run([sys.executable, '-m', module, flag], capture_output=True,
                          text=True, env=env, timeout=120, check=False)


@pytest.mark.startup
@pytest.mark.parametrize('flag', ['--help', '-h'])
@pytest.mark.parametrize('node', sorted(NODES))
def test_help_lists_every_parameter_without_starting_ros(node, flag):
    # ROS_DOMAIN_ID is invalid: rclpy.init would fail, so exit 0 shows it is never called.
    done = _run_help(NODES[node], flag)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ''
    text = done.stdout
    assert text.startswith(f'usage: {node}')
    for e in ENTRIES[node]():
        line = next((ln for ln in text.splitlines() if ln.startswith(f'  {e.name}  ')), None)
        assert line is not None, f'{e.name} missing from {node} --help'
        assert f'{e.type}, default {e.default}' in line and e.applies in line, line
        assert (not e.range or e.range in line) and (not e.choices or e.choices in line)
    assert 'qos_overrides.' in text and 'use_sim_time' in text


@pytest.mark.startup
def test_help_shows_ranges_and_task_defaults():
    planner = _run_help(NODES['planner_node'], '--help').stdout
    assert ('  replan_rate  double, default 20, range [0.5, 500]; at the next replan'
            in planner)
    assert "  inference  string, default 'cubature', one of linearize, cubature, unscented" \
        in planner
    simulator = _run_help(NODES['simulator_node'], '--help').stdout
    assert "  process_noise  double, default the task's, range [0, 1]; at once" in simulator
    assert "  initial_state  double[], default the task's x0; read-only" in simulator


def test_help_names_exactly_what_the_nodes_declare(ros):
    """The help (and so the README) cannot miss a parameter declared elsewhere."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter as RosParameter

    from i2c_ros.ros.executor_node import ExecutorNode
    from i2c_ros.ros.planner_node import PlannerNode
    from i2c_ros.ros.simulator_node import SimulatorNode

    executor = ExecutorNode(context=ros.context)
    simulator = SimulatorNode(context=ros.context, parameter_overrides=[
        RosParameter('bag_path', RosParameter.Type.STRING, '')])
    control = SingleThreadedExecutor(context=ros.context)
    planner = PlannerNode(control, context=ros.context)
    try:
        for name, node in (('simulator_node', simulator), ('planner_node', planner),
                           ('executor_node', executor)):
            declared = {p for p in node._parameters if not is_ros_parameter(p)}
            assert declared == {e.name for e in ENTRIES[name]()}, name
    finally:
        simulator.close()
        simulator.destroy_node()
        planner.destroy_node()
        executor.destroy_node()
        control.shutdown()


def _bad_yaml(tmp_path: Path) -> str:
    path = tmp_path / 'bad.yaml'
    path.write_text('planner_node: {ros__parameters: [unclosed\n')
    return str(path)


CASES = [
    ('planner_node', ['-p', 'replan_rate:=-1'], 'replan_rate: -1 refused: must be in [0.5, 500.0]'),
    ('planner_node', ['-p', 'replan_rate:=fast'], "replan_rate: 'fast' refused: must be a number"),
    ('planner_node', ['-p', 'iterations_per_replan:=2.5'],
     'iterations_per_replan: 2.5 refused: must be an integer'),
    ('planner_node', ['-p', 'inference:=cubatur'],
     'inference must be one of linearize, cubature, unscented'),
    ('planner_node', ['--params-file', '/no/such/file.yaml'],
     'cannot read the parameter file /no/such/file.yaml: No such file or directory'),
    ('planner_node', ['--params-file', 'BAD_YAML'], 'is not YAML'),
    ('planner_node', ['-p', 'task:=point_mass:absent'], "'point_mass' has no 'absent'"),
    ('simulator_node', ['-p', 'process_noise:=5.0'],
     'process_noise: 5.0 refused: must be in [0.0, 1.0]'),
    ('simulator_node', ['-p', 'seed:=abc'], "seed: 'abc' refused: must be an integer"),
    ('simulator_node', ['-p', 'command_format:=foo'],
     'command_format must be one of joint_state, float64_array, joint_trajectory'),
    ('simulator_node', ['--params-file', '/no/such/file.yaml'],
     'cannot read the parameter file /no/such/file.yaml'),
    ('simulator_node', ['--params-file', 'BAD_YAML'], 'is not YAML'),
    ('simulator_node', ['-p', 'task:=no_such_module:make'], "cannot import 'no_such_module'"),
    ('simulator_node', ['-p', 'task:=pendulm'], "unknown task 'pendulm'"),
]


@pytest.mark.startup
@pytest.mark.parametrize(('node', 'args', 'reason'), CASES,
                         ids=[f'{n}-{" ".join(a)}' for n, a, _ in CASES])
def test_start_up_errors_are_one_fatal_line(processes, tmp_path, node, args, reason):
    args = [_bad_yaml(tmp_path) if a == 'BAD_YAML' else a for a in args]
    env = {'PYTHONPATH': os.pathsep.join([EXAMPLES, str(REPO)])}
    proc = processes.start([sys.executable, '-m', NODES[node], '--ros-args',
                            '-p', "bag_path:=''", *args], node, env={**os.environ, **env})
    assert proc.wait(timeout=60) == 1
    log = processes.log(proc)
    lines = [ln for ln in log.splitlines() if ln.strip() and '[INFO]' not in ln]
    assert reason in log and 'Traceback' not in log, log
    assert len(lines) == 1 and '[FATAL]' in lines[0], log


def _value(v):
    if isinstance(v, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=v)
    return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)


def _call(ros, client, request):
    future = client.call_async(request)
    assert ros.spin_until(future.done, 10.0), 'service call timed out'
    return future.result()


@pytest.mark.parametrize(('node', 'params', 'settable'), [
    ('planner_node', ['replan_rate:=30', 'state_timeout:=2'], ['replan_rate',
                                                               'state_timeout']),
    ('simulator_node', ['process_noise:=0', 'command_timeout:=1', "bag_path:=''"],
     ['process_noise', 'command_timeout']),
])
def test_integers_for_doubles_at_start_and_through_the_services(ros, processes, node, params,
                                                                settable):
    args = [sys.executable, '-m', NODES[node], '--ros-args']
    for p in params:
        args += ['-p', p]
    proc = processes.start(args + ['-p', 'warmup_iterations:=20'] if node == 'planner_node'
                           else args, node)
    set_cli = ros.node.create_client(SetParameters, f'/{node}/set_parameters')
    get_cli = ros.node.create_client(GetParameters, f'/{node}/get_parameters')
    ready = 'ready' if node == 'planner_node' else 'simulating'  # services answer from then
    assert ros.spin_until(lambda: ready in processes.log(proc) and set_cli.service_is_ready()
                          and get_cli.service_is_ready() or proc.poll() is not None, 120.0)
    assert proc.poll() is None, processes.log(proc)
    started = {name: float(value) for name, value in (p.split(':=') for p in params)
               if name != 'bag_path'}
    values = _call(ros, get_cli, GetParameters.Request(names=sorted(started))).values
    for (name, want), got in zip(sorted(started.items()), values, strict=True):
        assert got.type == ParameterType.PARAMETER_DOUBLE and got.double_value == want, name
    request = SetParameters.Request(parameters=[Parameter(name=n, value=_value(1))
                                                for n in settable])
    results = _call(ros, set_cli, request).results
    assert all(r.successful for r in results), [r.reason for r in results]
    values = _call(ros, get_cli, GetParameters.Request(names=settable)).values
    assert [(v.type, v.double_value) for v in values] == \
        [(ParameterType.PARAMETER_DOUBLE, 1.0)] * len(settable)
    refused = _call(ros, set_cli, SetParameters.Request(parameters=[
        Parameter(name=settable[0], value=_value(10 ** 6))])).results[0]
    assert not refused.successful and refused.reason
    time.sleep(0.1)
    assert proc.poll() is None, processes.log(proc)
