"""launch/demo.launch.py without ``launch`` installed: its arguments and nodes are the launcher's.

The file is imported with small stand-ins for ``launch``, ``launch.actions``,
``launch.substitutions``, ``launch_ros`` and ``launch_ros.actions`` in ``sys.modules``
that record what the file builds; the opaque function is then performed with the
arguments' values, as ``ros2 launch`` would.
"""
from __future__ import annotations

import ast
import importlib.util
import re
import sys
import types
from pathlib import Path

import pytest
import yaml

from i2c_ros.ros import bringup

ROOT = Path(__file__).resolve().parents[1]
LAUNCH_FILE = ROOT / 'launch' / 'demo.launch.py'
TASKS = sorted(p.stem for p in (ROOT / 'config').glob('*.yaml')
               if not p.stem.endswith('_goals'))  # goal sequences, not parameter files
DEFAULTS_SET = {'planner_node': {'use_sim_time': False, 'command_format': 'joint_state'},
                'simulator_node': {'wait_for_planner': True, 'publish_clock': False,
                                   'time_scale': 1.0, 'command_format': 'joint_state',
                                   'control_source': 'command'}}
"""What the arguments' defaults set on each node over its parameter file."""


class Recorded:
    """A stand-in action: keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


def _stand_ins() -> dict[str, types.ModuleType]:
    modules = {name: types.ModuleType(name) for name in (
        'launch', 'launch.actions', 'launch.substitutions', 'launch_ros', 'launch_ros.actions')}
    modules['launch'].LaunchDescription = type('LaunchDescription', (Recorded,), {})
    modules['launch.actions'].DeclareLaunchArgument = type('DeclareLaunchArgument',
                                                           (Recorded,), {})
    modules['launch.actions'].OpaqueFunction = type('OpaqueFunction', (Recorded,), {})
    modules['launch.substitutions'].LaunchConfiguration = LaunchConfiguration
    modules['launch_ros.actions'].Node = type('Node', (Recorded,), {})
    return modules


@pytest.fixture
def launch(monkeypatch):
    """The launch file's description and a function performing its nodes for arguments."""
    for name, module in _stand_ins().items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('demo_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    entities = description.args[0]
    declared = [e for e in entities if type(e).__name__ == 'DeclareLaunchArgument']
    opaque = [e for e in entities if type(e).__name__ == 'OpaqueFunction']
    assert len(opaque) == 1 and entities[-1] is opaque[0]

    def nodes(**values):
        context = {e.args[0]: e.kwargs['default_value'] for e in declared} | values
        return opaque[0].kwargs['function'](context)

    return declared, nodes, module


def test_the_declared_arguments_are_the_launchers_table(launch):
    declared, _, _ = launch
    assert [(e.args[0], e.kwargs['default_value'], e.kwargs['description'])
            for e in declared] == [(a.name, a.default, a.description)
                                   for a in bringup.arguments()]


@pytest.mark.parametrize('task', TASKS)
def test_each_shipped_task_starts_both_nodes_with_its_parameter_file(launch, task):
    _, nodes, _ = launch
    started = nodes(task=task)
    doc = yaml.safe_load((ROOT / 'config' / f'{task}.yaml').read_text())
    assert [n.kwargs['executable'] for n in started] == ['planner_node', 'simulator_node']
    for node, spec in zip(started, bringup.launch_specs({'task': task}), strict=True):
        kwargs = node.kwargs
        assert kwargs['package'] == 'i2c_ros' and kwargs['output'] == 'screen'
        assert (kwargs['name'], kwargs['namespace']) == (spec.name, '')
        (parameters,) = kwargs['parameters']
        assert parameters == dict(spec.parameters)
        from_file = doc[spec.name]['ros__parameters']
        assert parameters == {**from_file, 'task': task, **DEFAULTS_SET[spec.name]}


def test_the_arguments_reach_the_nodes(launch):
    _, nodes, _ = launch
    planner, simulator = nodes(task='cartpole', namespace='/robot1', sim_time='true',
                               time_scale='4.0', control_source='policy')
    assert planner.kwargs['namespace'] == simulator.kwargs['namespace'] == '/robot1'
    (p,), (s,) = planner.kwargs['parameters'], simulator.kwargs['parameters']
    assert p['use_sim_time'] is True and s['publish_clock'] is True
    assert s['time_scale'] == 4.0 and s['control_source'] == 'policy'
    assert p['task'] == s['task'] == 'cartpole'


def test_a_bad_task_is_the_launchers_error(launch):
    _, nodes, _ = launch
    with pytest.raises(bringup.BringupError, match="no shipped parameter file for task 'x'"):
        nodes(task='x')


def test_the_docstring_documents_exactly_the_arguments(launch):
    _, _, module = launch
    documented = set(re.findall(r'``(\w+):=', module.__doc__))
    assert documented == {a.name for a in bringup.arguments()}


def test_the_file_imports_only_launch_launch_ros_and_i2c_ros():
    tree = ast.parse(LAUNCH_FILE.read_text())
    tops = {(a.name if isinstance(n, ast.Import) else n.module).split('.')[0]
            for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
            for a in (n.names if isinstance(n, ast.Import) else n.names[:1])}
    assert tops == {'launch', 'launch_ros', 'i2c_ros'}
