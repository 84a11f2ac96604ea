"""``i2c-ros solve`` prints a summary or one JSON object; bad arguments fail cleanly."""
import json
import subprocess
import sys

import pytest

KEYS = {'task', 'iterations', 'final_state', 'expected_cost', 'alpha', 'ms_per_iteration',
        'rollout_cost_p10', 'rollout_cost_p90'}


def _cli(*args):
    return subprocess.run([sys.executable, '-m', 'i2c_ros.cli', *args], capture_output=True,
                          text=True, timeout=300)


def test_solve_json_has_the_contract_keys():
    out = _cli('solve', '--task', 'pendulum', '--iterations', '20', '--rollouts', '10',
               '--json')
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert KEYS <= set(result)
    assert result['task'] == 'pendulum' and result['iterations'] == 20
    assert len(result['final_state']) == 2
    assert result['rollout_cost_p10'] <= result['rollout_cost_p90']


def test_prior_seeds_report_one_result_per_draw_and_their_spread():
    out = _cli('solve', '--task', 'pendulum', '--iterations', '10', '--rollouts', '5',
               '--prior-seed', '1', '--prior-seeds', '2', '--unsmoothed-terminal', '--json')
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result['prior_seed'] == 1 and result['smooth_terminal'] is False
    assert [d['prior_seed'] for d in result['prior_draws']] == [0, 1]
    assert result['prior_draws'][1]['rollout_cost_p10_p50_p90'][0] == pytest.approx(
        result['rollout_cost_p10'])
    assert result['prior_draws'][0]['rollout_cost_p10_p50_p90'][0] != pytest.approx(
        result['rollout_cost_p10'])
    assert set(result['prior_spread']) == {'median', 'min', 'max'}


def _json(*args):
    out = _cli('solve', '--iterations', '5', '--rollouts', '2', *args, '--json')
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_alpha_options_reach_the_solver():
    frozen = _json('--alpha', '0.07', '--freeze-alpha')
    assert frozen['alpha'] == pytest.approx(0.07) and frozen['alpha_adaptive'] is False
    damped = _json('--alpha', '0.07')
    free = _json('--alpha', '0.07', '--alpha-damping', '0')
    assert free['alpha_damping'] == 0.0 and damped['alpha_damping'] == 0.95
    assert free['alpha'] != pytest.approx(damped['alpha'], rel=1e-6)


def test_alpha_max_reaches_the_solver_and_zero_means_no_ceiling():
    capped = _json('--alpha-max', '0.0105')
    free = _json('--alpha-max', '0')
    default = _json()
    assert capped['alpha'] == pytest.approx(0.0105) and capped['alpha_max'] == 0.0105
    assert free['alpha'] > 0.011 and free['alpha_max'] == 0.0
    assert default['alpha_max'] == 1.0 and default['alpha'] == free['alpha']


def test_unsmoothed_terminal_reaches_the_solver():
    smoothed = _json('--rollouts', '5')
    unsmoothed = _json('--rollouts', '5', '--unsmoothed-terminal')
    assert unsmoothed['smooth_terminal'] is False and smoothed['smooth_terminal'] is True
    assert unsmoothed['expected_cost'] != pytest.approx(smoothed['expected_cost'], rel=1e-9)


def test_the_schedule_reaches_the_solver_and_reports_what_it_kept():
    plain = _json('--schedule', 'expert')
    best = _json()
    assert plain['schedule'] == plain['schedule_kept'] == 'expert'
    assert best['schedule'] == 'best'
    assert best['schedule_kept'] in {'expert', 'open_loop_first', 'tempered'}


@pytest.mark.parametrize('args', [('solve', '--task', 'acrobot'),
                                  ('solve', '--schedule', 'fastest'),
                                  ('solve', '--alpha-damping', '2'),
                                  ('solve', '--alpha-max', '-1'),
                                  ('solve', '--alpha', 'nan'),
                                  ('solve', '--alpha', 'high'),
                                  ('solve', '--iterations', '0'),
                                  ('solve', '--prior-seeds', '0'),
                                  ('solve', '--inference', 'magic')])
def test_bad_arguments_fail_without_traceback(args):
    out = _cli(*args)
    assert out.returncode != 0
    assert 'Traceback' not in out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith(('i2c-ros', 'usage'))


def test_an_unknown_command_is_one_line_without_the_hidden_ones():
    out = _cli('solv')
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "invalid choice: 'solv'" in lines[0], out.stderr
    assert "'solve'" in lines[0] and 'readme' not in lines[0]
    assert 'readme' not in _cli('--help').stdout
    assert _cli('readme', '--help').returncode == 0
