"""A solver failure in any command is one line on stderr with exit code 3, no traceback."""
import importlib
import textwrap

import pytest

from i2c_ros.commands import dispatch
from i2c_ros.solver import i2c as i2c_module
from i2c_ros.solver.constants import NOT_FINITE, SolverError

STIFF = '''
import numpy as np

from i2c_ros import tasks


def slider(gain=1e10, u_max=100.0):
    """A prismatic joint that one step at its effort limit moves far past its velocity limit."""
    dt = 0.02
    task = tasks.linear_quadratic(
        np.array([[1.0, dt], [0.0, 1.0]]), np.array([[0.0], [dt * gain]]), np.diag([1e2, 1.0]),
        1.0, np.diag([1e3, 1.0]), 30, x0=[0.0, 0.0], x_goal=[1.0, 0.0], u_min=-u_max,
        u_max=u_max, input_prior_cov=(0.5 * u_max) ** 2, dt=dt, name='stiff_slider')
    return task.with_options(joint_names=('slider',), actuated_joints=('slider',),
                             joint_kinds=('prismatic',), velocity_limits=(1.0,))
'''


@pytest.fixture
def stiff_task(tmp_path, monkeypatch):
    (tmp_path / 'stiff_tasks.py').write_text(textwrap.dedent(STIFF))
    monkeypatch.syspath_prepend(str(tmp_path))
    return 'stiff_tasks:slider'


def _one_line(capsys, command):
    err = capsys.readouterr().err
    assert 'Traceback' not in err and err.count('\n') == 1, err
    prefix = f'i2c-ros {command}: error: solver failed: '
    assert err.startswith(prefix), err
    return err[len(prefix):].rstrip('\n')


def test_a_lost_positive_definiteness_names_the_stiff_joint(stiff_task, capsys):
    """A real failure: a joint at 1e15 m/s^2, its covariances break at iteration 2."""
    code = dispatch.main(['solve', '--task', stiff_task, '--task-args', '{gain: 1e13}',
                          '--mode', 'feedback', '--inference', 'linearize', '--iterations', '5',
                          '--rollouts', '1'])
    message = _one_line(capsys, 'solve')
    assert code == dispatch.SOLVER_FAILED == 3
    assert message.startswith('E-step failed at iteration 2: a covariance lost positive '
                              'definiteness; joint slider accelerates 1e+15 m/s^2'), message
    assert 'lock it (planned_joints / locked_joints)' in message


def test_a_singular_posterior_names_the_stiff_joint(stiff_task, capsys):
    """A real failure: the posterior's state covariance cannot give the policy's gains."""
    code = dispatch.main(['solve', '--task', stiff_task, '--inference', 'linearize',
                          '--iterations', '5', '--rollouts', '1'])
    message = _one_line(capsys, 'solve')
    assert code == 3
    assert message.startswith('the posterior state covariance is singular (Singular matrix): '
                              'no policy can be read out; joint slider accelerates 1e+12 '
                              'm/s^2 at its effort limit (100 N)'), message


def test_the_same_task_without_the_stiff_joint_solves(stiff_task, capsys):
    """The failures above are the joint's: a gain of 1 solves (the tests can tell)."""
    for mode in ('feedback', 'expert'):
        code = dispatch.main(['solve', '--task', stiff_task, '--task-args', '{gain: 1.0}',
                              '--mode', mode, '--inference', 'linearize', '--iterations', '5',
                              '--rollouts', '1', '--json'])
        assert code == 0, capsys.readouterr().err


def test_a_non_finite_posterior_is_one_line(monkeypatch, capsys):
    """The compiled EM loop reports a non-finite posterior at iteration 4 (its status code)."""
    monkeypatch.setattr(i2c_module, 'em_compiled', lambda *args: (NOT_FINITE, 4))
    code = dispatch.main(['solve', '--task', 'pendulum', '--iterations', '5',
                          '--rollouts', '1'])
    assert code == 3
    assert _one_line(capsys, 'solve') == \
        'E-step failed at iteration 4: the posterior became non-finite'  # no joint: pendulum


def test_a_non_finite_posterior_of_a_stiff_task_names_its_joint(monkeypatch, capsys,
                                                                  stiff_task):
    monkeypatch.setattr(i2c_module, 'em_compiled', lambda *args: (NOT_FINITE, 4))
    code = dispatch.main(['solve', '--task', stiff_task, '--iterations', '5',
                          '--rollouts', '1'])
    assert code == 3
    assert _one_line(capsys, 'solve').startswith(
        'E-step failed at iteration 4: the posterior became non-finite; joint slider '
        'accelerates 1e+12 m/s^2')


@pytest.mark.parametrize(('command', 'argv'), [
    ('solve', []), ('table1', []), ('covariance', []), ('bench', []), ('demo', []),
    ('analyze', ['run.mcap']), ('replay', ['run.mcap']), ('reliability', ['faults']),
])
def test_every_command_reports_a_solver_failure_on_one_line(monkeypatch, capsys, command,
                                                            argv):
    """Each command's ``run`` raises; a message over several lines is joined with '; '."""
    def fail(args):
        raise SolverError('covariance-control terminal posterior is not positive definite\n'
                          '  at step 49\n\n(try a larger alpha)')

    module = importlib.import_module(dispatch.COMMANDS[command])
    monkeypatch.setattr(module, 'run', fail)
    assert dispatch.main([command, *argv]) == 3
    assert _one_line(capsys, command) == ('covariance-control terminal posterior is not '
                                          'positive definite; at step 49; (try a larger alpha)')


def test_usage_errors_keep_exit_code_2(capsys):
    assert dispatch.main(['solve', '--iterations', '0']) == dispatch.USAGE_ERROR == 2
    assert capsys.readouterr().err == 'i2c-ros solve: error: --iterations must be >= 1\n'
