"""One options object: every front end agrees with it, and bad values get one reason each."""
import argparse
import dataclasses
import inspect
import math
import pathlib

import numpy as np
import pytest
import yaml

from i2c_ros import tasks
from i2c_ros.commands import solve
from i2c_ros.inference.rules import rule_id
from i2c_ros.planner.receding_horizon import RecedingHorizon
from i2c_ros.ros import parameters
from i2c_ros.solver import constants
from i2c_ros.solver.i2c import I2C
from i2c_ros.solver.options import (
    COLD_OPTIONS,
    NONE,
    OPTIONS,
    SOLVER_OPTIONS,
    TASK_DEFAULT,
    Option,
    OptionsError,
    PlannerOptions,
    SolverOptions,
    check,
)
from i2c_ros.solver.policy import chi2_threshold

ROOT = pathlib.Path(__file__).resolve().parents[2]
NODE_OWN = {'task', 'task_args', 'robot_description', 'robot_description_timeout',
            'replan_rate', 'replan_trigger', 'plan_points', 'state_timeout',
            'max_state_age', 'autostart', 'command_format', 'command_points', 'inactive_output',
            'frame_id', 'policy_steps', 'policy_dtype', 'realtime_priority',
            'diagnostics_period', 'goal_tolerance_m', 'goal_tolerance_rad', 'start_output',
            'effort_offset',
            'position_weight', 'orientation_weight', 'joint_weight', 'velocity_weight',
            'torque_weight', 'terminal_scale'}
SOLVE_OWN = {'help', 'task', 'task_args', 'iterations', 'execute', 'rollouts', 'seed', 'prior_seed',
             'prior_seeds', 'json'}
I2C_ARGUMENTS = {'options', 'input_prior_mean', 'unscented', 'linearize_eps', 'compiled'}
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
               'gate_per_trajectory': False, 'predict_ahead': True,
               'input_bounds': 'squash', 'nuv_weight': 50.0, 'smooth_margin': 0.2}
    assert set(changes) == set(OPTIONS) - {'covariance_control'}
    planner = RecedingHorizon(tasks.pendulum(), {**changes, 'replan_rate': 5.0})
    assert planner.options.values() == {**changes, 'covariance_control': 'off'}
    s = planner.solver
    assert planner.task.horizon == 20 and planner.task.process_noise[0, 0] == 0.2
    assert s.options is planner.options.solver
    assert s.options.values() == {n: v for n, v in planner.options.values().items()
                                  if n in {o.name for o in SOLVER_OPTIONS}}
    assert (s.rule, s.mode, s.gate) == (rule_id('unscented'), constants.FB,
                                        constants.GATES['chi2'])
    assert s.threshold == chi2_threshold(0.9, 2)
    assert (s.alpha0, s.alpha_ceiling) == (0.02, math.inf)
    np.testing.assert_array_equal(s.input_prior_cov, [[3.0]])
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


def test_i2c_spells_no_option_itself():
    """``I2C`` takes the options object; its own keywords are problem data, not options."""
    params = dict(inspect.signature(I2C.__init__).parameters)
    params.pop('self'), params.pop('task')
    changes = params.pop('changes')
    assert changes.kind is changes.VAR_KEYWORD
    assert set(params) == I2C_ARGUMENTS and not set(params) & set(OPTIONS)
    assert params['options'].default is None
    assert all(p.kind is p.KEYWORD_ONLY for n, p in params.items() if n != 'options')
    assert I2C(tasks.pendulum(horizon=10)).options == SolverOptions()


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
    assert set(COLD_OPTIONS) == {'horizon', 'alpha', 'input_prior_cov', 'model_process_noise',
                                 'input_bounds', 'nuv_weight', 'smooth_margin'}
    base = PlannerOptions()
    assert base.cold_changes(base.updated({'iterations_per_replan': 3, 'mode': 'feedback'})) \
        == ()
    assert set(base.cold_changes(base.updated({'alpha': 0.1, 'horizon': 30}))) == {
        'alpha', 'horizon'}


def test_what_zero_stands_for_is_declared_and_the_description_says_it():
    """The field says what 0 stands for; the text says the same (fails if either changes)."""
    zeros = {name: o.zero for name, o in OPTIONS.items() if o.zero is not None}
    assert zeros == {'alpha': TASK_DEFAULT, 'input_prior_cov': TASK_DEFAULT,
                     'horizon': TASK_DEFAULT, 'model_process_noise': TASK_DEFAULT,
                     'alpha_max': NONE, 'covariance_control': NONE,
                     'input_bounds': TASK_DEFAULT}
    for name, o in OPTIONS.items():
        if o.kind is str:
            assert (o.zero is not None) == ('off' in o.choices), name
        else:
            assert ('0 means' in o.description) == (o.zero is not None), name
            assert o.zero is None or f'0 means {o.zero}' in o.description, name
    assert OPTIONS['covariance_control'].zero_value == 'off'
    assert OPTIONS['horizon'].zero_value == 0 and OPTIONS['alpha'].zero_value == 0.0


def test_the_meaning_of_zero_comes_from_the_field_not_the_text():
    worded = Option('x', 0.0, 'Some value; 0 means the task default.')
    assert worded.resolve(0.0, task_default=5.0) == 0.0
    declared = Option('x', 0.0, 'Some value.', zero=TASK_DEFAULT)
    assert declared.resolve(0.0, task_default=5.0, none=7.0) == 5.0
    assert declared.resolve(2.0, task_default=5.0) == 2.0
    assert Option('x', 1.0, 'A ceiling.', zero=NONE).resolve(0, task_default=5.0,
                                                           none=math.inf) == math.inf
    for bad in (dict(default=True, zero=NONE), dict(default='a', choices=('a',), zero=NONE),
                dict(default=0.0, zero='nothing')):
        with pytest.raises(ValueError, match='zero'):
            Option('x', description='d', **bad)


def test_the_solver_reads_zero_as_its_declaration_says():
    task = tasks.linear_covariance()
    default = I2C(task)
    assert default.alpha0 == task.alpha0 and default.alpha_ceiling == 1.0
    np.testing.assert_array_equal(default.input_prior_cov, task.input_prior_cov)
    assert not default.covariance_controlled
    zeros = I2C(task, alpha=0.0, alpha_max=0.0, input_prior_cov=0.0, covariance_control='off')
    assert (zeros.alpha0, zeros.alpha_ceiling) == (task.alpha0, math.inf)
    np.testing.assert_array_equal(zeros.input_prior_cov, task.input_prior_cov)
    given = I2C(task, alpha=0.2, alpha_max=3.0, input_prior_cov=4.0,
                covariance_control='exact')
    assert (given.alpha0, given.alpha_ceiling) == (0.2, 3.0) and given.covariance_controlled
    np.testing.assert_array_equal(given.input_prior_cov, [[4.0]])
    assert given.solve(iterations=2).extras['schedule'] == 'exact'
    options = PlannerOptions(model_process_noise=0.0, horizon=0)
    assert options.resolved('horizon', task_default=50) == 50
    assert options.resolved('model_process_noise') is None
    assert PlannerOptions(horizon=20).resolved('horizon', task_default=50) == 20


def test_a_check_between_two_options_is_the_declarations():
    with pytest.raises(OptionsError) as err:
        SolverOptions(covariance_control='exact', smooth_terminal=False)
    assert err.value.reasons == {'smooth_terminal': 'smooth_terminal=False applies to the '
                                 'terminal cost, not to covariance_control'}
    with pytest.raises(OptionsError, match='smooth_terminal'):
        SolverOptions(smooth_terminal=False).updated({'covariance_control': 'anneal'})
    assert SolverOptions(smooth_terminal=False).covariance_control == 'off'
