"""Tasks by name, plugin entry point or import path; malformed plugins give one clear line."""
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.tasks import TaskError
from i2c_ros.tasks.registry import parse_task_args

EXAMPLES = Path(__file__).resolve().parents[2] / 'examples'

PLUGINS = '''
import numpy as np
from i2c_ros import tasks


def good(horizon=20, goal=1.0):
    return tasks.linear_quadratic(np.eye(2), np.array([[0.0], [1.0]]), np.eye(2), 1.0,
                                  np.eye(2), horizon=horizon, x0=np.zeros(2), x_goal=goal)


def raises(**kwargs):
    raise RuntimeError('no robot attached')


def not_a_task():
    return 42


def wrong_shape():
    return good().with_options(x0=np.zeros(3))


def nan_dynamics():
    return good().with_options(dynamics=lambda x, u: np.full_like(x, np.nan))


def wrong_features():
    return good().with_options(phi=lambda x: x[:, :1])


value = 3
'''


@pytest.fixture
def plugins(tmp_path, monkeypatch):
    (tmp_path / 'my_plugins.py').write_text(textwrap.dedent(PLUGINS))
    (tmp_path / 'broken_plugin.py').write_text('import not_installed_anywhere\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_builtin_names_and_import_paths_resolve(plugins):
    assert tasks.make('pendulum', horizon=10).horizon == 10
    task = tasks.make('my_plugins:good', '{horizon: 7, goal: 2.0}')
    assert task.horizon == 7 and np.allclose(task.zT_target, 2.0)
    assert tasks.make('my_plugins:good', {'horizon': 5}, horizon=6).horizon == 6
    assert tasks.make('my_plugins:good', optional={'seed': 3}).horizon == 20


@pytest.mark.parametrize(('spec', 'args', 'message'), [
    ('acrobot', None, "unknown task 'acrobot'; choose one of pendulum"),
    ('missing_module:f', None, "cannot import 'missing_module' (ModuleNotFoundError"),
    ('broken_plugin:f', None, "cannot import 'broken_plugin' (ModuleNotFoundError"),
    ('my_plugins:absent', None, "'my_plugins' has no 'absent'"),
    ('my_plugins:value', None, 'is a int, not a factory'),
    ('my_plugins:raises', None, 'the factory raised RuntimeError: no robot attached'),
    ('my_plugins:not_a_task', None, 'expected an i2c_ros.tasks.Task, got int'),
    ('my_plugins:wrong_shape', None, 'x0 must be 2 finite numbers'),
    ('my_plugins:nan_dynamics', None, 'dynamics returned non-finite values'),
    ('my_plugins:wrong_features', None, 'phi must return shape (5, 2)'),
    ('my_plugins:good', '{horizn: 3}', "bad task_args ['horizn']"),
    ('my_plugins:good', '[1, 2]', 'task_args must be a mapping'),
    ('my_plugins:good', '{horizon: [', 'task_args is not valid YAML/JSON'),
    (':good', None, "an import path is 'package.module:factory'"),
])
def test_malformed_plugins_give_one_clear_line(plugins, spec, args, message):
    with pytest.raises(TaskError) as info:
        tasks.make(spec, args)
    text = str(info.value)
    assert message in text and '\n' not in text


def test_task_args_parse_yaml_and_json():
    assert parse_task_args('{"a": 1, "b": [1, 2]}') == {'a': 1, 'b': [1, 2]}
    assert parse_task_args('a: 1\nb: x') == {'a': 1, 'b': 'x'}
    assert parse_task_args('') == {} and parse_task_args(None) == {}


def test_installed_entry_points_are_discovered(tmp_path, monkeypatch):
    dist = tmp_path / 'my_robot-1.0.dist-info'
    dist.mkdir()
    (dist / 'METADATA').write_text('Metadata-Version: 2.1\nName: my-robot\nVersion: 1.0\n')
    (dist / 'entry_points.txt').write_text('[i2c_ros.tasks]\nmy_robot = my_robot_tasks:make\n'
                                           'broken = my_robot_tasks:absent\n')
    (tmp_path / 'my_robot_tasks.py').write_text(
        'from i2c_ros import tasks\n\ndef make(horizon=12):\n'
        '    return tasks.pendulum(horizon=horizon)\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    assert 'my_robot' in tasks.registry.names()
    assert tasks.make('my_robot').horizon == 12
    with pytest.raises(TaskError, match="entry point 'my_robot_tasks:absent' does not load"):
        tasks.make('broken')


def test_solve_runs_a_user_task_from_its_module():
    env_path = str(EXAMPLES)
    out = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'solve', '--task',
                          'point_mass:make_task', '--task-args', '{goal: [1.0, 0.5]}',
                          '--iterations', '40', '--rollouts', '10', '--json'],
                         capture_output=True, text=True, timeout=120,
                         env={**_env(), 'PYTHONPATH': env_path + ':' + _env()['PYTHONPATH']})
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result['task'] == 'point_mass' and 'success_rate' not in result
    assert np.allclose(result['final_state'][:2], [1.0, 0.5], atol=0.05)
    bad = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'solve', '--task',
                          'point_mass:nothing'], capture_output=True, text=True, timeout=60,
                         env={**_env(), 'PYTHONPATH': env_path + ':' + _env()['PYTHONPATH']})
    assert bad.returncode == 2 and 'Traceback' not in bad.stderr
    assert bad.stderr.strip().count('\n') == 0 and "has no 'nothing'" in bad.stderr


def _env():
    root = str(Path(__file__).resolve().parents[2])
    return {**os.environ, 'PYTHONPATH': os.pathsep.join(
        p for p in (root, os.environ.get('PYTHONPATH', '')) if p)}


def test_json_task_args_read_exponents_as_floats():
    """YAML 1.1 reads JSON's ``1e-06`` as a string; JSON text is read as JSON."""
    args = parse_task_args('{"x0_cov": 1e-06, "u_max": 1e4, "q0": [1E2, -2.5e-3], "n": 3}')
    assert args == {'x0_cov': 1e-06, 'u_max': 1e4, 'q0': [100.0, -2.5e-3], 'n': 3}
    assert all(isinstance(v, float) for v in (args['x0_cov'], args['u_max'], *args['q0']))
    assert isinstance(args['n'], int)


def test_yaml_task_args_read_yaml_12_floats():
    args = parse_task_args('{x0_cov: 1e-06, a: 1e4, b: -.5, c: +.5, d: 1.0e5, e: .5, f: 12, '
                           'g: "1e4", h: .inf, i: 1.5e+3, j: abc}')
    assert args == {'x0_cov': 1e-06, 'a': 1e4, 'b': -0.5, 'c': 0.5, 'd': 1e5, 'e': 0.5, 'f': 12,
                    'g': '1e4', 'h': float('inf'), 'i': 1500.0, 'j': 'abc'}
    assert isinstance(args['a'], float) and isinstance(args['f'], int)
    assert parse_task_args('x0_cov: 1e-06\nhorizon: 80') == {'x0_cov': 1e-06, 'horizon': 80}
    assert parse_task_args('{horizon: 80, goal: [1e0, 2]}') == {'horizon': 80, 'goal': [1.0, 2]}


TYPED = '''
from collections.abc import Mapping, Sequence
from typing import Literal, Optional

import numpy as np

from my_plugins import good


def typed(gain: float = 1.0, steps: int = 2, flag: bool = True, label: str = '',
          names: Sequence[str] = (), weights: Optional[Mapping[str, float]] = None,
          offset: tuple[float, float] = (0.0, 0.0), side: Literal['left', 'right'] = 'left',
          matrix: np.ndarray | None = None, anything=None):
    return good()
'''


@pytest.fixture
def typed_plugin(plugins):
    (plugins / 'typed_plugin.py').write_text(textwrap.dedent(TYPED))
    return 'typed_plugin:typed'


@pytest.mark.parametrize(('args', 'line'), [
    ({'gain': 'abc'}, "task_args gain needs a number, got 'abc' (str)"),
    ({'gain': True}, 'task_args gain needs a number, got True (bool)'),
    ({'gain': None}, 'task_args gain needs a number, got None (NoneType)'),
    ({'steps': 2.5}, 'task_args steps needs an integer, got 2.5 (float)'),
    ({'flag': 1}, 'task_args flag needs true or false, got 1 (int)'),
    ({'label': 3}, 'task_args label needs a string, got 3 (int)'),
    ({'names': 'ab'}, "task_args names needs a list of strings, got 'ab' (str)"),
    ({'names': ['a', 2]}, "task_args names needs a list of strings, got ['a', 2] (list)"),
    ({'weights': {'a': 'x'}},
     "task_args weights needs a mapping of strings to numbers or null, got {'a': 'x'} (dict)"),
    ({'weights': [1.0]},
     'task_args weights needs a mapping of strings to numbers or null, got [1.0] (list)'),
    ({'offset': [1.0]}, 'task_args offset needs a list of 2 numbers, got [1.0] (list)'),
    ({'side': 'up'}, "task_args side needs one of 'left', 'right', got 'up' (str)"),
])
def test_a_task_argument_of_the_wrong_type_is_one_line_naming_it(typed_plugin, args, line):
    with pytest.raises(TaskError) as info:
        tasks.make(typed_plugin, args)
    assert str(info.value) == f'task {typed_plugin!r}: {line}'


def test_arguments_that_fit_their_annotations_reach_the_factory(typed_plugin):
    fits = {'gain': 2, 'steps': np.int64(3), 'flag': False, 'label': 'x', 'names': ('a', 'b'),
            'weights': {'a': 1}, 'offset': np.array([1.0, 2.0]), 'side': 'right',
            'matrix': 'not checked: an array annotation', 'anything': object()}
    assert tasks.make(typed_plugin, fits).horizon == 20
    assert tasks.make(typed_plugin, {'weights': None}).horizon == 20  # Optional


@pytest.mark.parametrize(('spec', 'args', 'line'), [
    ('pendulum', '{"R": "abc"}', "task 'pendulum': task_args R needs a number, got 'abc' (str)"),
    ('pendulum', '{horizon: 1e2}',
     "task 'pendulum': task_args horizon needs an integer, got 100.0 (float)"),
    ('urdf', '{robot: ur5, q0: [a, b]}',
     "task 'urdf': task_args q0 needs a list of numbers or null, got ['a', 'b'] (list)"),
    ('urdf', '{robot: ur5, x0_cov: "1e-6"}',
     "task 'urdf': task_args x0_cov needs a number, got '1e-6' (str)"),
    ('ur5_reach', '{"x0_cov": "abc"}',
     "task 'ur5_reach': task_args x0_cov needs a number, got 'abc' (str)"),  # urdf_task's
    ('double_pendulum', '{planned_joints: 1}',
     "task 'double_pendulum': task_args planned_joints needs a list of strings or null, "
     'got 1 (int)'),
    ('urdf', '{robot: ur5, armature: [x]}',
     "task 'urdf': task_args armature needs a number, a list of numbers, a mapping of "
     "strings to numbers or null, got ['x'] (list)"),
])
def test_the_builtin_factories_annotations_are_checked_before_they_run(spec, args, line):
    with pytest.raises(TaskError) as info:
        tasks.make(spec, args)
    assert str(info.value) == line


def test_solve_reads_json_task_args_and_names_a_wrong_type_in_one_line(capsys):
    from i2c_ros.commands import dispatch

    code = dispatch.main(['solve', '--task', 'pendulum', '--task-args',
                          '{"process_noise": 1e-06, "horizon": 20}', '--iterations', '2',
                          '--rollouts', '1', '--json'])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert json.loads(out.out)['task'] == 'pendulum'
    code = dispatch.main(['solve', '--task', 'pendulum', '--task-args', '{"R": "abc"}'])
    err = capsys.readouterr().err
    assert code == 2 and 'Traceback' not in err
    assert err == ("i2c-ros solve: error: task 'pendulum': task_args R needs a number, "
                   "got 'abc' (str)\n")
