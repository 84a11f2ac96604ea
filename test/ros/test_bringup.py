"""The launcher (i2c_ros.ros.bringup): launch arguments, node specs, command lines, start-up.

Plain tests, no ROS graph, except the one that reads the command line's parameters back
through rclpy (it takes a domain, so it is marked ``ros``).
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest
import yaml

from i2c_ros.ros import bringup
from i2c_ros.ros.processes import ChildError, ChildProcesses
from i2c_ros.ros.share import config_path, shipped_tasks
from i2c_ros.wire import names
from i2c_ros.wire.decode import COMMAND_FORMATS

REPO = Path(__file__).resolve().parents[2]
SHIPPED = sorted(p.stem for p in (REPO / 'config').glob('*.yaml')
                 if not p.stem.endswith('_goals'))  # goal sequences, not parameter files
LAUNCH_SET = {names.PLANNER_NODE: {'use_sim_time', 'command_format'},
              names.SIMULATOR_NODE: {'wait_for_planner', 'publish_clock', 'time_scale',
                                     'command_format', names.CONTROL_SOURCE}}
"""What the launch arguments set on each node beside the parameter file and the task."""


def _config(task: str) -> dict[str, dict]:
    doc = yaml.safe_load((REPO / 'config' / f'{task}.yaml').read_text())
    return {node: doc[node]['ros__parameters'] for node in LAUNCH_SET}


def test_the_argument_table_offers_every_shipped_task_and_parses_its_types():
    table = {a.name: a for a in bringup.arguments()}
    assert list(table) == ['task', 'task_args', 'bag_path', 'namespace', 'sim_time',
                           'time_scale', 'command_format', names.CONTROL_SOURCE]
    assert len(SHIPPED) >= 4 and shipped_tasks() == SHIPPED
    assert table['task'].description.endswith(', '.join(SHIPPED))
    assert all(f in table['command_format'].description for f in COMMAND_FORMATS)
    assert all(c in table[names.CONTROL_SOURCE].description for c in names.CONTROL_SOURCES)
    defaults = {name: a.parse(a.default) for name, a in table.items()}
    assert defaults == {'task': 'pendulum', 'task_args': '', 'bag_path': '', 'namespace': '',
                        'sim_time': False, 'time_scale': 1.0, 'command_format': 'joint_state',
                        names.CONTROL_SOURCE: names.CONTROL_SOURCE_COMMAND}
    assert [table['sim_time'].parse(t) for t in ('1', 'True', 'yes', 'no', 'off', '')] == \
        [True, True, True, False, False, False]
    with pytest.raises(bringup.BringupError, match=r'^time_scale:=fast is not a number$'):
        table['time_scale'].parse('fast')


@pytest.mark.parametrize('task', SHIPPED)
def test_every_shipped_task_gives_both_nodes_with_its_parameter_file(task):
    planner, simulator = bringup.launch_specs({'task': task})
    config = _config(task)
    for spec in (planner, simulator):
        assert (spec.executable, spec.name, spec.namespace) == (spec.name, spec.name, '')
        assert spec.module == f'i2c_ros.ros.{spec.name}'
        file_values = config[spec.name]
        set_here = LAUNCH_SET[spec.name] | {names.TASK}
        assert {k: v for k, v in spec.parameters.items() if k not in set_here} == \
            {k: v for k, v in file_values.items() if k not in set_here}
        assert set(spec.parameters) == set(file_values) | set_here
        assert spec.parameters[names.TASK] == task
    assert planner.parameters['use_sim_time'] is False
    assert simulator.parameters['publish_clock'] is False
    assert simulator.parameters['wait_for_planner'] is True
    assert 'bag_path' not in simulator.parameters  # the simulator's default bags/<task>-<UTC>


def test_launch_arguments_reach_the_nodes():
    planner, simulator = bringup.launch_specs({
        'task': 'cartpole', 'task_args': '{horizon: 80}', 'bag_path': '/tmp/run.mcap',
        'namespace': 'robot1/', 'sim_time': 'true', 'time_scale': '4',
        'command_format': 'float64_array', names.CONTROL_SOURCE: 'policy'})
    assert planner.namespace == simulator.namespace == '/robot1'
    assert planner.parameters['use_sim_time'] is True
    assert simulator.parameters['publish_clock'] is True and 'use_sim_time' not in \
        simulator.parameters
    assert simulator.parameters['time_scale'] == 4.0
    assert planner.parameters['command_format'] == simulator.parameters['command_format'] == \
        'float64_array'
    assert simulator.parameters[names.CONTROL_SOURCE] == 'policy'
    assert names.CONTROL_SOURCE not in planner.parameters
    assert simulator.parameters['bag_path'] == '/tmp/run.mcap'
    assert planner.parameters['task_args'] == simulator.parameters['task_args'] == \
        '{horizon: 80}'


@pytest.mark.parametrize(('values', 'message'), [
    ({'task': 'pendulm'}, "no shipped parameter file for task 'pendulm'; the tasks with one "
                          'are ' + ', '.join(SHIPPED)),
    ({'task': 'linear_covariance'}, "no shipped parameter file for task 'linear_covariance'"),
    ({'tsak': 'pendulum'}, 'unknown launch argument tsak; the arguments are task, task_args'),
])
def test_a_bad_task_or_argument_is_one_readable_error(values, message):
    with pytest.raises(bringup.BringupError) as error:
        bringup.launch_specs(values)
    assert str(error.value).startswith(message) and '\n' not in str(error.value)


def test_without_a_given_value_the_parameter_file_keeps_its_own(tmp_path):
    """``i2c-ros demo`` sets only the task, its arguments and the bag; a user's file keeps
    its command format, and a file's ``/**`` entry reaches both nodes."""
    path = tmp_path / 'mine.yaml'
    path.write_text('/**:\n  ros__parameters: {command_format: float64_array, seed: 3}\n'
                    'planner_node:\n  ros__parameters: {task: other, horizon: 40}\n'
                    '/simulator_node:\n  ros__parameters: {process_noise: 1e-5, seed: 4}\n')
    planner, simulator = bringup.node_specs('point_mass:make_task', path,
                                            task_args='{goal: [1, 2]}', bag_path='run.mcap')
    assert planner.parameters == {'command_format': 'float64_array', 'seed': 3,
                                  'horizon': 40, 'task': 'point_mass:make_task',
                                  'task_args': '{goal: [1, 2]}'}
    assert simulator.parameters == {'command_format': 'float64_array', 'seed': 4,
                                    'process_noise': 1e-5, 'task': 'point_mass:make_task',
                                    'task_args': '{goal: [1, 2]}', 'wait_for_planner': True,
                                    'bag_path': 'run.mcap'}
    bare, _ = bringup.node_specs('pendulum', None)
    assert bare.parameters == {'task': 'pendulum'}


@pytest.mark.parametrize(('text', 'message'), [
    (None, 'cannot read the parameter file {path}: No such file or directory'),
    ('planner_node: {ros__parameters: [unclosed\n', 'the parameter file {path} is not YAML: '),
    ('- a list\n', 'the parameter file {path} is not a mapping of node names'),
    ('planner_node: {ros__parameters: [1, 2]}\n',
     'the parameter file {path}: planner_node has no mapping ros__parameters'),
])
def test_a_bad_parameter_file_is_one_readable_error(tmp_path, text, message):
    path = tmp_path / 'params.yaml'
    if text is not None:
        path.write_text(text)
    with pytest.raises(bringup.BringupError) as error:
        bringup.node_specs('pendulum', path)
    assert str(error.value).startswith(message.format(path=path))
    assert '\n' not in str(error.value)


def test_the_command_line_sets_every_parameter_then_the_overrides():
    spec = bringup.NodeSpec('simulator_node', 'sim2', '/robot1',
                            {'task': 'pendulum', 'seed': 3, 'process_noise': 1e-05,
                             'wait_for_planner': True, 'initial_state': [0.5, 0.0],
                             'bag_path': "it's \"here\".mcap"})
    cmd = bringup.command_line(spec, ['seed:=4'], python='PY')
    assert cmd == ['PY', '-m', 'i2c_ros.ros.simulator_node', '--ros-args',
                   '-r', '__node:=sim2', '-r', '__ns:=/robot1',
                   '-p', 'task:="pendulum"', '-p', 'seed:=3', '-p', 'process_noise:=1e-05',
                   '-p', 'wait_for_planner:=true', '-p', 'initial_state:=[0.5, 0.0]',
                   '-p', 'bag_path:="it\'s \\"here\\".mcap"', '-p', 'seed:=4']
    planner, _ = bringup.node_specs('pendulum', None)
    assert bringup.command_line(planner, python='PY') == [
        'PY', '-m', 'i2c_ros.ros.planner_node', '--ros-args', '-p', 'task:="pendulum"']
    with pytest.raises(bringup.BringupError, match='parameter initial_state: '):
        bringup.ros_value('initial_state', [])


VALUES = {'text': 'a\nb "q" \'x\' é {y: 1} \\ end', 'small': 1e-05, 'count': 7, 'flag': True,
          'empty': '', 'numbers': [0.1, 2.0], 'names': ['a', 'b c'], 'number_text': '1.5',
          'large': 1e20, 'negative': -0.5, 'whole': 3.0}


def test_rcl_reads_every_value_of_the_command_line_back_with_its_type(ros_domain_id):
    """The ``-p`` texts of :func:`bringup.ros_value` as rcl parses them (a node's overrides)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    args = ['node', '--ros-args']
    for name, value in VALUES.items():
        args += ['-p', f'{name}:={bringup.ros_value(name, value)}']
    context = Context()
    rclpy.init(args=args, context=context, domain_id=ros_domain_id)
    try:
        node = Node('readback', context=context,
                    automatically_declare_parameters_from_overrides=True)
        got = {}
        for name in VALUES:
            value = node.get_parameter(name).value
            got[name] = list(value) if not isinstance(value, (str, bool, int, float)) else value
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert got == VALUES
    assert {n: type(v) for n, v in got.items()} == {n: type(v) for n, v in VALUES.items()}


def test_the_environment_is_a_private_graph(monkeypatch):
    monkeypatch.setenv('ROS_STATIC_PEERS', 'elsewhere')
    monkeypatch.delenv('RMW_IMPLEMENTATION', raising=False)
    env = bringup.environment(142)
    assert env['ROS_DOMAIN_ID'] == '142' and env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 'ROS_STATIC_PEERS' not in env and env['PYTHONUNBUFFERED'] == '1'
    assert env['RMW_IMPLEMENTATION'] == 'rmw_fastrtps_cpp'
    monkeypatch.setenv('RMW_IMPLEMENTATION', 'rmw_cyclonedds_cpp')
    assert bringup.environment(142)['RMW_IMPLEMENTATION'] == 'rmw_cyclonedds_cpp'


def _echo(text: str, code: int | None = None) -> list[str]:
    """A command prefix that prints its arguments (the node's command line) and ``text``,
    then exits with ``code`` (``None``: runs on, as a node does)."""
    end = 'time.sleep(60)' if code is None else f'sys.exit({code})'
    return [sys.executable, '-c', 'import json, sys, time; print(json.dumps(sys.argv[1:])); '
            f'print({text!r}, flush=True); {end}']


def test_start_runs_the_command_line_after_the_prefix_and_waits_for_the_ready_line(tmp_path):
    planner, simulator = bringup.node_specs('pendulum', config_path('pendulum'),
                                            bag_path=str(tmp_path / 'x.mcap'))
    with ChildProcesses(tmp_path, env=dict(os.environ)) as children:
        proc = bringup.start(children, planner, ['horizon:=50'], prefix=_echo('[INFO]: ready'),
                             log_name='planner-2')
        bringup.wait_until_ready(children, proc, planner, 60.0)
        log = tmp_path / 'planner-2.log'
        assert json.loads(log.read_text().splitlines()[0]) == \
            bringup.command_line(planner, ['horizon:=50'])
        failing = bringup.start(children, simulator,
                                prefix=_echo('[FATAL] [simulator_node]: no such task', 1))
        with pytest.raises(ChildError) as error:
            bringup.wait_until_ready(children, failing, simulator, 60.0)
    assert str(error.value) == ('simulator_node exited early (1): no such task; log: '
                                f'{tmp_path / "simulator_node.log"}')
    assert simulator.ready_log == 'planner matched' and planner.ready_log == 'ready'


def test_waiting_for_a_line_that_does_not_come_times_out(tmp_path):
    planner, _ = bringup.node_specs('pendulum', None)
    progress: list[float] = []
    with ChildProcesses(tmp_path) as children:
        proc = children.start([sys.executable, '-c', 'import time; time.sleep(30)'],
                              'planner_node')
        with pytest.raises(ChildError, match="planner_node: no 'ready' after 0 s"):
            bringup.wait_until_ready(children, proc, planner, 0.3, progress.append)
    assert progress and progress == sorted(progress) and progress[-1] < 1.0


def test_the_executor_arrangement_moves_the_planners_command_aside(tmp_path):
    config = tmp_path / 'p.yaml'
    config.write_text(yaml.safe_dump({
        names.PLANNER_NODE: {'ros__parameters': {'replan_rate': 10.0}},
        names.EXECUTOR_NODE: {'ros__parameters': {names.POLICY_TIMEOUT: 0.3}}}))
    planner, simulator = bringup.node_specs('pendulum', config, task_args='{horizon: 40}',
                                            namespace='/r1', command_format='float64_array',
                                            control_source=names.CONTROL_SOURCE_POLICY)
    planner, executor, simulator = bringup.executor_specs(planner, simulator, config)
    assert planner.remaps == (bringup.PLANNER_COMMAND_ASIDE,)
    assert planner.parameters['replan_rate'] == 10.0
    assert executor.executable == executor.name == names.EXECUTOR_NODE
    assert executor.namespace == '/r1'
    assert executor.parameters == {names.POLICY_TIMEOUT: 0.3, names.TASK: 'pendulum',
                                   'task_args': '{horizon: 40}',
                                   'command_format': 'float64_array'}
    assert simulator.parameters[names.CONTROL_SOURCE] == names.CONTROL_SOURCE_COMMAND
    line = bringup.command_line(planner)
    i = line.index('-r', line.index('__ns:=/r1'))
    assert line[i + 1] == 'command:=planner_command'
    assert '-r' not in bringup.command_line(executor)[5:]
    assert executor.ready_log == 'ready'
