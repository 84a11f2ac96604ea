"""``i2c-ros bench --quick --json``: contract keys, positive finite values (no timing targets)."""
import json
import math
import subprocess
import sys

import pytest

KEYS = ('pendulum_cubature_ms_per_iter', 'cartpole_cubature_ms_per_iter',
        'pendulum_linearize_ms_per_iter', 'cartpole_linearize_ms_per_iter',
        'pendulum_replan_ms', 'cartpole_replan_ms', 'act_us',
        'user_task_compiled_ms_per_iter', 'user_task_numpy_ms_per_iter')


def test_bench_quick_json_has_the_contract_keys():
    out = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'bench', '--quick', '--json'],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    for key in KEYS:
        value = result[key]
        assert isinstance(value, float) and math.isfinite(value) and value > 0.0, key
    for name in ('pendulum', 'cartpole'):
        replan = result['replanning'][name]
        assert replan['shift_steps'] >= 1
        assert replan['iterations_per_replan'] >= 1
    curve = result['horizon_curve']
    assert [p['horizon'] for p in curve['points']] == sorted(p['horizon'] for p in curve['points'])
    assert all(p['ms_per_iter'] > 0.0 for p in curve['points'])
    assert 0.0 < curve['fit']['r2'] <= 1.0
    assert all(p['ms_per_iter'] > 0.0 for p in result['dimension_curve']['points'])
    assert result['user_task']['task'] == 'user_pendulum:make_task'
    machine = result['machine']
    assert machine['cores'] >= 1 and machine['numba'] and machine['numpy']
    assert machine['date_utc'].endswith('Z') and 'commit' in machine


def test_bench_table_and_bad_runs():
    out = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'bench', '--quick', '--runs',
                          '1'], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert 'cartpole' in out.stdout and 'speed-up' in out.stdout and 'R^2' in out.stdout
    bad = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'bench', '--runs', '0'],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and 'Traceback' not in bad.stderr


def test_the_panda_reach_key_times_the_seven_arm_joints_with_the_fingers_locked(monkeypatch):
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    from i2c_ros.evaluation import benchmarks

    timed = []
    real = benchmarks.ms_per_iteration

    def record(task, inference, runs, iterations, **options):
        timed.append((task, inference))
        return real(task, inference, runs, iterations, **options)

    monkeypatch.setattr(benchmarks, 'ms_per_iteration', record)
    figures = benchmarks.arm_figures(runs=1, iterations=2)
    assert list(figures) == ['panda_reach_linearize_ms_per_iter']
    value = figures['panda_reach_linearize_ms_per_iter']
    assert isinstance(value, float) and math.isfinite(value) and value > 0.0
    [(task, inference)] = timed
    assert inference == 'linearize' and task.horizon == 50 and task.compiled is not None
    assert task.actuated_joints == tuple(f'panda_joint{i}' for i in range(1, 8))
    assert task.locked_joints == ('panda_finger_joint1', 'panda_finger_joint2')
