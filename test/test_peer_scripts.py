"""scripts/peers/ (crocoddyl's BoxFDDP as a peer in its own environment): the exported task
is the task (its check step is the task's step, the layout is refused where the peer cannot
follow), the peer's gains enter the project's rollouts with crocoddyl's sign, and, where
.venv-peer-crocoddyl exists, crocoddyl's cost of a trajectory past every bound and its
model's step equal the project's and its plan scores as it says."""
import importlib.util
import json
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.baselines import ilqr
from i2c_ros.baselines.lqr import feedback_policy
from i2c_ros.evaluation.rollouts import rollout

ROOT = Path(__file__).resolve().parents[1]
PEERS = ROOT / 'scripts' / 'peers'
PEER_PYTHON = ROOT / '.venv-peer-crocoddyl' / 'bin' / 'python'
SHORT = {'horizon': 12}


def _script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f'peers_{name}', PEERS / f'{name}.py')
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope='module')
def exporter() -> ModuleType:
    return _script('export_task')


@pytest.fixture(scope='module')
def evaluator() -> ModuleType:
    return _script('evaluate_peer')


def test_the_export_is_the_tasks_numbers(exporter):
    task = tasks.make('ur5_reach', SHORT)
    out = json.loads(json.dumps(exporter.export(task, 'ur5', SHORT)))
    n = task.nx // 2
    assert Path(out['urdf']).is_file() and out['urdf'].endswith('ur5_robot.urdf')
    assert out['horizon'] == 12 and out['dt'] == task.dt and out['frame'] == 'tool0'
    np.testing.assert_array_equal(out['Q'], np.diag(task.Q))
    np.testing.assert_array_equal(out['Qf'], np.diag(task.Qf))
    np.testing.assert_array_equal(out['u_max'], task.u_max)
    us0 = np.array(out['us0'])
    assert np.all(np.abs(us0) <= task.u_max)
    step = task.dynamics(np.array(out['x0'])[None], us0[:1])[0]
    np.testing.assert_allclose(out['check']['step_x0_u0'], step, rtol=0, atol=1e-15)
    probe = out['check']['cost']
    xs = np.array(probe['xs'])
    assert np.abs(xs[:, n:]).max() > max(task.velocity_limits)  # past the speed bounds
    assert probe['cost'] == pytest.approx(float(task.cost(xs, np.array(probe['us']))))
    if task.joint_limits is not None:
        assert out['limits']['speed'] == pytest.approx(list(task.joint_limits.bounds()[2]))


def test_the_export_refuses_features_the_peer_does_not_build(exporter):
    task = tasks.make('ur5_reach', {**SHORT, 'orientation_weight': 1.0})
    with pytest.raises(ValueError, match='features'):
        exporter.layout(task)


def test_the_peers_gains_enter_with_crocoddyls_sign(evaluator):
    task = tasks.make('ur5_reach', {**SHORT, 'joint_limits': False})
    plan = ilqr(task)
    K = plan.info['gains']
    assert np.abs(K).max() > 0.0
    peer = {'xs': plan.xs.tolist(), 'us': plan.us.tolist(), 'K': (-K).tolist()}
    mine = rollout(task, evaluator.peer_policy(task, peer), n=20, seed=3).costs
    theirs = rollout(task, feedback_policy(task, plan.xs, plan.us, K), n=20, seed=3).costs
    np.testing.assert_allclose(mine, theirs, rtol=1e-12)
    flipped = {**peer, 'K': K.tolist()}
    wrong = rollout(task, evaluator.peer_policy(task, flipped), n=20, seed=3).costs
    assert np.mean(wrong) > np.mean(theirs)
    with pytest.raises(ValueError, match='peer plan'):
        evaluator.peer_policy(task, {**peer, 'us': plan.us[:-1].tolist()})


@pytest.mark.skipif(not PEER_PYTHON.exists(),
                    reason='no .venv-peer-crocoddyl (scripts/peers/setup-crocoddyl.sh)')
def test_crocoddyl_solves_the_same_problem(tmp_path, exporter, evaluator):
    task_json, peer_json = tmp_path / 'task.json', tmp_path / 'peer.json'
    export = subprocess.run([sys.executable, str(PEERS / 'export_task.py'), 'ur5_reach',
                             json.dumps(SHORT)], cwd=ROOT, capture_output=True, text=True,
                            timeout=300, env={'PYTHONPATH': str(ROOT), 'PATH': '/usr/bin:/bin'})
    assert export.returncode == 0, export.stderr
    task_json.write_text(export.stdout)
    solved = subprocess.run([str(PEER_PYTHON), str(PEERS / 'crocoddyl_ur5.py'), str(task_json),
                             '--repeats', '1', '--max-iter', '200'], cwd=ROOT,
                            capture_output=True, text=True, timeout=300)
    assert solved.returncode == 0, solved.stderr
    peer = json.loads(solved.stdout)
    peer_json.write_text(solved.stdout)
    check = peer['model_check']
    assert check['cost_past_the_bounds_relative'] < 1e-12
    assert max(check['point_at_x0'], check['gravity_at_goal'], check['step_x0_u0']) < 1e-9
    assert np.all(np.array(peer['max_u_over_u_max']) <= 1.0 + 1e-12)
    out = evaluator.evaluate(peer, seeds=2, rollouts=10, iterations=None)
    assert out['crocoddyl']['plan_cost'] == pytest.approx(peer['cost'], rel=1e-9)
    assert len(out['crocoddyl']['seeds']) == 2
