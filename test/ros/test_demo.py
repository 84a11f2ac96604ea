"""The main job: ``i2c-ros demo`` closes the loop over DDS and swings the pendulum up."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from i2c_ros.analysis.analyze import analyze_bag
from i2c_ros.analysis.plots import FIGURES
from i2c_ros.wire import names

pytestmark = [pytest.mark.ros, pytest.mark.slow]

KEYS = {'task', 'duration_s', 'upright', 'time_to_upright_s', 'cost', 'replan_hz',
        'solve_ms_p50', 'solve_ms_p99', 'command_latency_ms_p50', 'command_latency_ms_p99',
        'states', 'commands', 'rejected_messages', 'bag'}


def test_demo_swings_the_pendulum_up_within_5_s_and_holds_it(tmp_path, ros_domain_id):
    bag = tmp_path / 'demo.mcap'
    out = subprocess.run(
        [sys.executable, '-m', 'i2c_ros.cli', 'demo', '--task', 'pendulum', '--duration', '8',
         '--bag', str(bag), '--domain-id', str(ros_domain_id), '--json'],
        capture_output=True, text=True, timeout=400)
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout)
    assert KEYS <= set(result)
    assert result['upright'] is True
    assert result['time_to_upright_s'] is not None and result['time_to_upright_s'] <= 5.0
    assert result['states'] >= 140
    assert result['commands'] >= 0.95 * result['states']
    assert result['rejected_messages'] == 0
    assert result['replan_hz'] > 15.0
    assert bag.exists() and result['bag'] == str(bag)
    # The nodes send every status key the bag tools read (i2c_ros.wire.names).
    summary = analyze_bag(bag).summary
    assert set(names.PLANNER_KEYS) <= set(summary['planner_status'])
    assert names.REJECTED_COMMANDS in summary['simulator_status']
    assert summary['planner_task'] == 'pendulum'
    assert summary['planner_parameters']['task'] == 'pendulum'  # fetched once matched
    for key in ('command_latency_ms_p99', 'round_trip_ms_p99', 'duration_s'):
        assert result[key] == summary[key], key
    assert 0 < result['command_latency_ms_p50'] < result['round_trip_ms_p50']
    report, plots = Path(result['report']), Path(result['plots'])
    assert report == bag.with_suffix('.html') and report.stat().st_size > 50_000
    assert sorted(p.name for p in plots.glob('*.png')) == sorted(f'{n}.png' for n in FIGURES)


@pytest.mark.startup
def test_demo_refuses_bad_arguments_cleanly(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'demo', '--duration', '-1',
                          '--bag', str(tmp_path / 'x.mcap')], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode != 0
    assert 'Traceback' not in out.stderr
    assert 'duration' in out.stderr


@pytest.mark.startup
@pytest.mark.parametrize(('extra', 'reason'), [
    (['--param', 'planner_node-horizon=50'],
     "bad --param 'planner_node-horizon=50'; use NODE:NAME:=VALUE"),
    (['--param', 'someone:horizon:=50'], "bad --param 'someone:horizon:=50'"),
    (['--config', 'BAD_YAML'], 'the parameter file BAD_YAML is not YAML: '),
])
def test_demo_refuses_a_bad_param_or_parameter_file_before_starting_a_node(tmp_path, extra,
                                                                         reason):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('planner_node: {ros__parameters: [unclosed\n')
    extra = [str(bad) if a == 'BAD_YAML' else a for a in extra]
    out = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'demo', '--duration', '1',
                          '--bag', str(tmp_path / 'x.mcap'), *extra],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and 'Traceback' not in out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith('i2c-ros demo: error: ' + reason.replace('BAD_YAML', str(bad)))
    assert 'planner ready' not in out.stderr and not (tmp_path / 'x.mcap').exists()


def test_demo_runs_a_user_task_from_its_module(tmp_path, ros_domain_id, monkeypatch):
    """A task factory on PYTHONPATH, closed loop over DDS, the bag analysed."""
    import os

    examples = Path(__file__).resolve().parents[2] / 'examples'
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(
        [str(examples), str(examples.parent), os.environ.get('PYTHONPATH', '')])}
    bag = tmp_path / 'point_mass.mcap'
    out = subprocess.run(
        [sys.executable, '-m', 'i2c_ros.cli', 'demo', '--task', 'point_mass:make_task',
         '--task-args', '{goal: [1.0, 0.5]}', '--config', str(examples / 'point_mass.yaml'),
         '--duration', '6', '--bag', str(bag), '--domain-id', str(ros_domain_id), '--json'],
        capture_output=True, text=True, timeout=400, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout)
    assert 'upright' not in result and 'time_to_upright_s' not in result
    x, y = result['final_state'][:2]
    assert abs(x - 1.0) < 0.1 and abs(y - 0.5) < 0.1, result['final_state']
    assert result['commands'] >= 0.95 * result['states'] > 80
    assert result['cost'] is not None and result['rejected_messages'] == 0
    monkeypatch.syspath_prepend(str(examples))
    summary = analyze_bag(bag, task_name='point_mass:make_task').summary  # named by the user:
    assert summary['task'] == 'point_mass' and not summary['upright_defined']
    assert any('import path' in w for w in analyze_bag(bag).summary['warnings'])  # not the bag


def test_demo_shows_why_a_node_died(tmp_path, ros_domain_id):
    out = subprocess.run(
        [sys.executable, '-m', 'i2c_ros.cli', 'demo', '--task', 'pendulum', '--duration', '2',
         '--bag', str(tmp_path / 'x.mcap'), '--domain-id', str(ros_domain_id),
         '--param', "planner_node:task_args:='{no_such_argument: 1}'"],
        capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and 'Traceback' not in out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert 'planner_node exited early (1): cannot start:' in last
    assert "bad task_args ['no_such_argument']" in last


def test_demo_runs_a_users_urdf_without_a_config(tmp_path, ros_domain_id):
    """``--task urdf`` with a URDF file and no ``--config``: the URDF defaults, stated once,
    recorded in the summary and received by the planner; its commands answer the states."""
    pytest.importorskip('pinocchio')
    robots = pytest.importorskip('example_robot_data.robots_loader')
    from i2c_ros.tasks.robots.shipped import UR5_Q0, UR5_TARGET

    relative = 'ur_description/urdf/ur5_robot.urdf'
    urdf = str(Path(robots.getModelPath(relative)) / relative)
    task_args = json.dumps({'urdf': urdf, 'frame': 'tool0', 'q0': list(UR5_Q0),
                            'target_position': list(UR5_TARGET), 'dt': 0.02,
                            'position_weight': 1e4, 'input_prior_std': 0.2})
    bag = tmp_path / 'urdf.mcap'
    out = subprocess.run(
        [sys.executable, '-m', 'i2c_ros.cli', 'demo', '--task', 'urdf', '--task-args', task_args,
         '--duration', '4', '--bag', str(bag), '--domain-id', str(ros_domain_id), '--json',
         '--no-report'], capture_output=True, text=True, timeout=400)
    assert out.returncode == 0, out.stderr[-3000:]
    notes = [line for line in out.stderr.splitlines() if 'URDF defaults' in line]
    assert len(notes) == 1 and notes[0].startswith(
        "demo: no config for 'urdf'; URDF defaults: inference linearize, replan "), out.stderr
    result = json.loads(out.stdout)
    defaults = result['config_defaults']
    planner = defaults['planner_node']
    assert result['config'] is None and defaults['text'] in notes[0]
    assert planner['inference'] == 'linearize' and planner['horizon'] == 50
    assert 1.0 <= planner['replan_rate'] <= 20.0 and defaults['replan_ms'] > 0
    assert f"replan {planner['replan_rate']:g} Hz" in notes[0]
    # the states before the first plan (a cold solve from the first received state, about
    # half a second under load) get no command (start_output none): 0.8, not every state
    assert result['states'] >= 100 and result['commands'] >= 0.8 * result['states']
    assert result['rejected_messages'] == 0
    recorded = analyze_bag(bag).summary['planner_parameters']
    assert recorded['inference'] == 'linearize' and recorded['horizon'] == 50
    assert recorded['replan_rate'] == planner['replan_rate']
    assert recorded['iterations_per_replan'] == planner['iterations_per_replan']


UR5_JOINTS = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
              'wrist_2_joint', 'wrist_3_joint')


def test_demo_sends_a_goal_sequence_and_reports_each_goal(tmp_path, ros_domain_id):
    """``--goals``: a pose goal then a joints goal, published by the demo over DDS at their
    times to the planner (which takes both) and recorded by the simulator; the summary
    reports each one. Whether the arm reaches them is a figure of the planner (measured in
    docs/results), not checked here."""
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    goals = tmp_path / 'goals.yaml'
    posture = dict(zip(UR5_JOINTS, (0.5, -1.3, 1.5, -1.8, -1.57, 0.0), strict=True))
    goals.write_text('- {at: 0.0, position: [0.45, 0.20, 0.35], frame_id: world}\n'
                     f'- {{at: 2.5, joints: {json.dumps(posture)}}}\n')
    bag = tmp_path / 'goals.mcap'
    out = subprocess.run(
        [sys.executable, '-m', 'i2c_ros.cli', 'demo', '--task', 'ur5_reach', '--goals',
         str(goals), '--duration', '6', '--bag', str(bag), '--domain-id', str(ros_domain_id),
         '--json', '--no-report'], capture_output=True, text=True, timeout=400)
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout)
    first, second = result['goals']
    assert (first['kind'], first['at_s'], second['kind'], second['at_s']) == (
        'pose', 0.0, 'joints', 2.5)
    assert first['position'] == [0.45, 0.2, 0.35] and second['joints'] == posture
    assert second['time_s'] - first['time_s'] == pytest.approx(2.5, abs=0.2)  # sent on time
    for goal in (first, second):
        assert isinstance(goal['reached'], bool) and goal['states'] > 50
        assert (goal['time_to_reach_s'] is None) == (not goal['reached'])
        assert np.isfinite(goal['position_error_m'])
    assert first['orientation_error_rad'] is None  # a point goal: no angle asked
    assert np.isfinite(second['orientation_error_rad'])  # a joints goal: its largest joint error
    assert result['goals_refused'] == 0 and 'task_args' not in result  # no orientation asked
    assert 'reached' not in result  # the task's own target is no goal of this run
    assert result['goal_latency_ms_p99'] is not None and result['goal_latency_ms_p99'] > 0
    summary = analyze_bag(bag).summary
    assert summary['topics']['/goal_pose']['count'] == 1
    assert summary['topics']['/goal_joints']['count'] == 1
    assert summary['planner_status']['goals'] == '2'  # the planner took both
    assert summary['goals'] == [{k: v for k, v in g.items() if k != 'at_s'}
                                for g in result['goals']]
