"""One options object: every front end agrees with it, and bad values get one reason each."""
import argparse
import dataclasses
import inspect
import math
import pathlib

import pytest
import yaml

from i2c_ros import tasks
from i2c_ros.commands import solve
from i2c_ros.planner.receding_horizon import RecedingHorizon
from i2c_ros.ros import parameters
from i2c_ros.solver.i2c import I2C
from i2c_ros.solver.options import (
    COLD_OPTIONS,
    OPTIONS,
    SOLVER_ARGUMENTS,
    OptionsError,
    PlannerOptions,
    SolverOptions,
    check,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]
NODE_OWN = {'task', 'task_args', 'robot_description', 'robot_description_timeout',
            'replan_rate', 'replan_trigger', 'plan_points', 'state_timeout',
            'max_state_age', 'autostart', 'command_format', 'command_points', 'inactive_output',
            'frame_id', 'policy_steps', 'realtime_priority'}
SOLVE_OWN = {'help', 'task', 'task_args', 'iterations', 'execute', 'rollouts', 'seed', 'prior_seed',
             'prior_seeds', 'json'}
I2C_ARGUMENTS = {'input_prior_mean', 'unscented', 'linearize_eps', 'compiled'}
STATED_SCHEDULE = {'task', 'replan_rate', 'replan_trigger', 'iterations_per_replan',
                   'warmup_iterations'}


def test_the_ros_parameters_are_the_options_and_the_nodes_own():
    declared = {s.name: s for s in parameters.PLANNER}
    assert len(declared) == len(parameters.PLANNER)
    for name, spec in declared.items():
        if name in NODE_OWN:
            assert name not in OPTIONS
        else:
            assert spec == OPTIONS[name], name
        d = parameters.descriptor(spec)
        assert d.read_only == spec.read_only and d.name == name
        if spec.kind is float:
            rng = d.floating_point_range[0]
            assert (rng.from_value, rng.to_value) == (spec.low, spec.high), name
        elif spec.kind is int:
            rng = d.integer_range[0]
            assert (rng.from_value, rng.to_value) == (spec.low, spec.high), name
    assert set(declared) - NODE_OWN == set(OPTIONS) - set(parameters.OFFLINE_ONLY)
    assert 'restarts the plan cold' in parameters.descriptor(OPTIONS['horizon']).description


def test_the_node_values_become_the_planner_options():
    values = {s.name: s.default for s in parameters.PLANNER}
    values.update(horizon=50, alpha_max=0.5, replan_rate=10.0)
    options = parameters.planner_options(values)
    assert options.horizon == 50 and options.solver.alpha_max == 0.5
    assert options.values() == {**PlannerOptions().values(), 'horizon': 50, 'alpha_max': 0.5}


def _solve_parser():
    parser = argparse.ArgumentParser()
    solve.add_arguments(parser)
    return parser


def test_the_solve_flags_are_options_with_their_defaults():
    parser = _solve_parser()
    seen = set()
    for action in parser._actions:
        if action.dest in SOLVE_OWN:
            continue
        opt = OPTIONS[action.dest]
        seen.add(action.dest)
        assert action.default == opt.default and type(action.default) is opt.kind, action.dest
        if opt.choices:
            assert tuple(action.choices) == opt.choices
    assert seen == set(solve.SOLVER_FLAGS)
    args = parser.parse_args(['--stochastic', '--freeze-alpha', '--unsmoothed-terminal',
                              '--alpha', '0.07', '--alpha-max', '0', '--gate', 'chi2'])
    chosen = SolverOptions.from_mapping({n: getattr(args, n) for n in solve.SOLVER_FLAGS})
    assert chosen == SolverOptions(certainty_equivalent=False, alpha_adaptive=False,
                                   smooth_terminal=False, alpha=0.07, alpha_max=0.0,
                                   gate='chi2')
    assert parser.parse_args([]).certainty_equivalent is True


def test_the_receding_horizon_takes_every_planner_option_to_its_solver():
    changes = {'horizon': 20, 'iterations_per_replan': 4, 'warmup_iterations': 7,
               'model_process_noise': 0.2, 'refresh_input_cov': False,
               'expert_execution': False, 'inference': 'unscented', 'mode': 'feedback',
               'gate': 'chi2', 'gate_probability': 0.9, 'certainty_equivalent': False,
               'alpha': 0.02, 'alpha_adaptive': False, 'alpha_damping': 0.5,
               'alpha_max': 0.0, 'input_prior_cov': 3.0, 'smooth_terminal': False,
               'schedule': 'open_loop_first', 'open_loop_iterations': 3,
               'tempered_prior_scale': 2.0, 'execution_gate': 'posterior',
               'gate_per_trajectory': False}
    assert set(changes) == set(OPTIONS) - {'covariance_control'}
    planner = RecedingHorizon(tasks.pendulum(), {**changes, 'replan_rate': 5.0})
    assert planner.options.values() == {**changes, 'covariance_control': 'off'}
    s = planner.solver
    assert planner.task.horizon == 20 and planner.task.process_noise[0, 0] == 0.2
    assert (s.inference, s.mode_name, s.p, s.certainty_equivalent) == (
        'unscented', 'feedback', 0.9, False)
    assert (s.alpha0, s.alpha_adaptive, s.alpha_damping, s.alpha_max) == (
        0.02, False, 0.5, math.inf)
    assert s.input_prior_cov[0, 0] == 3.0 and s.smooth_terminal is False
    assert (s.schedule, s.open_loop_iterations, s.tempered_prior_scale, s.execution_gate,
            s.gate_per_trajectory) == ('open_loop_first', 3, 2.0, 'posterior', False)
    planner.warm_up()
    assert planner.plan.solution.iterations == 7


def test_the_config_files_set_known_options_and_restate_no_default():
    node = {s.name: s for s in parameters.NODE}
    for task in ('pendulum', 'cartpole'):
        cfg = yaml.safe_load((ROOT / 'config' / f'{task}.yaml').read_text())
        for name, value in cfg['planner_node']['ros__parameters'].items():
            opt = OPTIONS.get(name) or node.get(name)
            assert opt is not None, f'{task}.yaml: unknown parameter {name}'
            assert opt.check(value) is None, (task, name, value)
            assert name in STATED_SCHEDULE or opt.coerce(value) != opt.default, \
                f'{task}.yaml restates the default of {name}'


def test_i2c_takes_its_option_defaults_from_the_options_object():
    defaults = SolverOptions().to_i2c_kwargs()
    params = dict(inspect.signature(I2C.__init__).parameters)
    params.pop('self'), params.pop('task')
    for name, p in params.items():
        if name in I2C_ARGUMENTS or p.kind is p.VAR_KEYWORD:
            continue
        if name == 'options':
            assert p.default in (None, SolverOptions())
            continue
        assert name in defaults, f'I2C declares {name!r}, which the options object does not know'
        assert p.default == defaults[name], f'I2C default {name}={p.default!r}, options say ' \
            f'{defaults[name]!r}'
    assert set(SOLVER_ARGUMENTS) == I2C_ARGUMENTS
    if 'options' not in params:
        assert set(defaults) <= set(params)


@pytest.mark.parametrize('name, value, reason', [
    ('alpha_damping', 2.0, 'alpha_damping must be in [0.0, 1.0], got 2.0'),
    ('alpha', float('nan'), 'alpha must be in [0.0, 1000000.0], got nan'),
    ('alpha', 'high', "alpha must be a number, got 'high'"),
    ('alpha', True, 'alpha must be a number, got True'),
    ('horizon', True, 'horizon must be an integer, got True'),
    ('horizon', 2.5, 'horizon must be an integer, got 2.5'),
    ('horizon', 6000, 'horizon must be in [0, 5000], got 6000'),
    ('certainty_equivalent', 1, 'certainty_equivalent must be true or false, got 1'),
    ('mode', 'closed_loop', 'mode must be one of open_loop, feedback, expert, got '
     "'closed_loop'"),
    ('covariance_control', True, 'covariance_control must be a string, got True'),
    ('gating', 'soft', "unknown option 'gating'"),
])
def test_a_bad_value_gets_one_readable_reason(name, value, reason):
    assert check({name: value}) == {name: reason}
    with pytest.raises(OptionsError) as err:
        PlannerOptions.from_mapping({name: value})
    assert str(err.value) == reason and err.value.reasons == {name: reason}
    assert isinstance(err.value, ValueError)


def test_every_bad_value_is_reported_and_good_ones_are_not():
    bad = {'alpha_damping': -1.0, 'mode': 'x', 'horizon': 10, 'alpha_max': 2}
    reasons = check(bad)
    assert set(reasons) == {'alpha_damping', 'mode'}
    with pytest.raises(OptionsError) as err:
        PlannerOptions().updated(bad)
    assert set(err.value.reasons) == {'alpha_damping', 'mode'}
    assert '\n' not in str(err.value) and str(err.value).count(';') == 1


def test_an_int_for_a_float_is_converted_and_a_bool_is_never_a_number():
    options = SolverOptions(alpha_damping=1, alpha_max=2)
    assert type(options.alpha_damping) is float and options.alpha_damping == 1.0
    assert type(options.alpha_max) is float
    assert type(PlannerOptions.from_mapping({'alpha': 3}).solver.alpha) is float
    assert OPTIONS['alpha'].check(3) is None
    for name in ('alpha', 'horizon'):
        assert OPTIONS[name].check(False) is not None
    with pytest.raises(OptionsError):
        SolverOptions(alpha_adaptive=0)
    with pytest.raises(OptionsError):
        PlannerOptions(warmup_iterations=0)


def test_the_objects_are_frozen_and_a_section_knows_only_its_own_names():
    options = PlannerOptions()
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.horizon = 5
    with pytest.raises(OptionsError, match="unknown option 'horizon'"):
        SolverOptions.from_mapping({'horizon': 5})
    with pytest.raises(OptionsError, match='solver must be a SolverOptions'):
        PlannerOptions(solver={'mode': 'expert'})
    updated = options.updated({'horizon': 5, 'mode': 'feedback'})
    assert (updated.horizon, updated.solver.mode) == (5, 'feedback')
    assert options == PlannerOptions()


def test_cold_options_and_their_changes():
    assert set(COLD_OPTIONS) == {'horizon', 'alpha', 'input_prior_cov', 'model_process_noise'}
    base = PlannerOptions()
    assert base.cold_changes(base.updated({'iterations_per_replan': 3, 'mode': 'feedback'})) \
        == ()
    assert set(base.cold_changes(base.updated({'alpha': 0.1, 'horizon': 30}))) == {
        'alpha', 'horizon'}


def test_the_i2c_keywords_translate_the_zero_sentinels():
    kwargs = SolverOptions().to_i2c_kwargs()
    assert kwargs['alpha'] is None and kwargs['input_prior_cov'] is None
    assert kwargs['p'] == 0.95 and kwargs['covariance_control'] is False
    kwargs = SolverOptions(alpha=0.2, alpha_max=0.0, input_prior_cov=4.0,
                           gate_probability=0.9, covariance_control='exact').to_i2c_kwargs()
    assert (kwargs['alpha'], kwargs['alpha_max'], kwargs['input_prior_cov']) == (
        0.2, math.inf, 4.0)
    assert kwargs['p'] == 0.9 and kwargs['covariance_control'] == 'exact'
    solver = I2C(tasks.linear_covariance(), **kwargs)
    assert solver.covariance_control and solver.covariance_schedule == 'exact'
