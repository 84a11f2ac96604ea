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
