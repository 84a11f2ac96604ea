"""``i2c-ros demo --goals FILE``: the file's goals, their checks, the schedule, the summary line.

Everything here runs before a node would start (no ROS graph); the closed loop with goals
is test/ros/test_demo.py's.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.commands import CommandError, demo, demo_goals, dispatch

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / 'config' / 'ur5_goals.yaml'


def _file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'goals.yaml'
    path.write_text(text)
    return path


def test_a_goals_file_gives_pose_and_joints_goals_in_time_order(tmp_path):
    path = _file(tmp_path, """
- {at: 2, joints: {cart: 0.5}, velocities: {cart: 0.1}}
- {at: 0.5, position: [0.4, 0.1, 0.3], orientation: [1, 0, 0, 0], frame_id: world}
- {at: 1, position: [0.4, 0.1, 0.3]}
""")
    first, second, third = demo_goals.read_goals(path)
    assert [g.at for g in (first, second, third)] == [0.5, 1.0, 2.0]
    assert first.goal.kind == 'pose' and first.goal.frame_id == 'world'
    assert np.allclose(first.goal.position, [0.4, 0.1, 0.3])
    assert np.allclose(first.goal.orientation, [1, 0, 0, 0])
    assert second.goal.orientation is None and second.goal.frame_id == ''
    assert third.goal.kind == 'joints' and dict(third.goal.joints) == {'cart': 0.5}
    assert dict(third.goal.velocities) == {'cart': 0.1}


@pytest.mark.parametrize(('text', 'reason'), [
    ('- {at: 0, position: [1, 2]\n', 'is not YAML: '),
    ('{at: 0, position: [1, 2, 3]}\n', 'must be a non-empty list of goals'),
    ('[]\n', 'must be a non-empty list of goals'),
    ('- [1, 2, 3]\n', 'goal 1 must be a mapping with at and position or joints'),
    ('- {position: [1, 2, 3]}\n', 'goal 1: at must be a number of seconds >= 0, got None'),
    ('- {at: -1, position: [1, 2, 3]}\n', 'goal 1: at must be a number of seconds >= 0'),
    ('- {at: .nan, position: [1, 2, 3]}\n', 'goal 1: at must be a number of seconds >= 0'),
    ('- {at: 0, position: [1, 2]}\n', 'goal 1: position must be a list of 3 numbers'),
    ('- {at: 0, position: [1, 2, x]}\n', 'goal 1: position must be a list of 3 numbers'),
    ('- {at: 0, position: [1, 2, 3], orientation: [0, 0, 1]}\n',
     'goal 1: orientation must be a list of 4 numbers'),
    ('- {at: 0, position: [1, 2, 3], frame_id: 3}\n', 'goal 1: frame_id must be text'),
    ('- {at: 0, position: [1, 2, 3], joints: {a: 1}}\n',
     'goal 1 must have either position or joints'),
    ('- {at: 0}\n', 'goal 1 must have either position or joints'),
    ('- {at: 0, position: [1, 2, 3], speed: 2}\n', "goal 1: unknown keys ['speed']"),
    ('- {at: 0, joints: {}}\n', 'goal 1: joints must map joint names to numbers'),
    ('- {at: 0, joints: [1, 2]}\n', 'goal 1: joints must map joint names to numbers'),
    ('- {at: 0, joints: {a: 1}}\n- {at: 1, joints: {a: 1}, velocities: {a: fast}}\n',
     'goal 2: velocities must map joint names to numbers'),
])
def test_a_malformed_goals_file_is_one_line_naming_the_entry(tmp_path, text, reason):
    path = _file(tmp_path, text)
    with pytest.raises(CommandError) as caught:
        demo_goals.read_goals(path)
    message = str(caught.value)
    assert message.startswith(f'the goals file {path}: {reason}'), message
    assert '\n' not in message


def test_a_missing_goals_file_is_one_line(tmp_path):
    with pytest.raises(CommandError, match='cannot be read: No such file'):
        demo_goals.read_goals(tmp_path / 'none.yaml')


def test_goals_are_checked_against_the_task_and_the_run_time(tmp_path):
    cartpole = tasks.cartpole()
    path = _file(tmp_path, '- {at: 0, joints: {cart: 0.5}}\n- {at: 4, joints: {cart: 0.1}}\n')
    goals = demo_goals.read_goals(path)
    demo_goals.check_goals(path, cartpole, goals, duration=5.0)
    with pytest.raises(CommandError, match=r'goal 2 at 4 s comes after the run \(--duration 3'):
        demo_goals.check_goals(path, cartpole, goals, duration=3.0)
    pose = demo_goals.read_goals(_file(tmp_path, '- {at: 1, position: [0.1, 0, 0]}\n'))
    with pytest.raises(CommandError, match=r"goal 1 \(at 1 s\): task 'cartpole' takes no pose"):
        demo_goals.check_goals(path, cartpole, pose, duration=5.0)


def test_the_demo_refuses_a_bad_goals_file_before_starting_a_node(tmp_path, capsys):
    bag = tmp_path / 'x.mcap'
    code = dispatch.main(['demo', '--task', 'cartpole', '--duration', '2', '--bag', str(bag),
                          '--goals', str(_file(tmp_path, '- {at: 0, joints: {pole: 1.0}}\n'))])
    err = capsys.readouterr().err
    assert code == 2 and err.count('\n') == 1 and 'Traceback' not in err
    assert err.startswith(f'i2c-ros demo: error: the goals file {tmp_path / "goals.yaml"}: '
                          "goal 1 (at 0 s): unknown goal joints ['pole']")
    assert 'planner ready' not in err and not bag.exists()


def test_an_orientation_goal_adds_the_orientation_weight_unless_the_task_args_set_it():
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    ur5 = tasks.make('ur5_reach')
    goals = demo_goals.read_goals(SHIPPED)
    args = demo_goals.orientation_args(ur5, '{horizon: 40}', goals)
    assert args == {'horizon': 40, 'orientation_weight': 1000.0}  # 0.1 x position weight 1e4
    assert demo_goals.orientation_args(ur5, '{orientation_weight: 5}', goals) is None
    positions = [g for g in goals if g.goal.orientation is None]
    assert demo_goals.orientation_args(ur5, '', positions) is None  # the task as shipped
    assert demo_goals.args_text(args) == '{"horizon": 40, "orientation_weight": 1000.0}'


def test_the_shipped_ur5_goals_are_four_two_with_orientation_all_taken_by_the_task():
    """Reachable: each within the arm's reach and its frame; the closed loop reaches them
    (offline and over DDS, docs/results)."""
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    from i2c_ros.tasks.robots.kinematics import frame_pose, inverse_kinematics, quaternion_matrix

    goals = demo_goals.read_goals(SHIPPED)
    assert len(goals) == 4 and sum(g.goal.orientation is not None for g in goals) == 2
    ur5 = tasks.make('ur5_reach', demo_goals.orientation_args(tasks.make('ur5_reach'), '',
                                                              goals))
    demo_goals.check_goals(SHIPPED, ur5, goals, duration=14.0)
    for g in goals:  # a posture within the joint limits reaches each exactly
        rotation = None if g.goal.orientation is None else quaternion_matrix(g.goal.orientation)
        q = inverse_kinematics(ur5, ur5.x0[:6], g.goal.position, rotation)
        p, R = frame_pose(ur5, q)
        assert np.linalg.norm(p - g.goal.position) < 1e-6
        if rotation is not None:
            assert np.linalg.norm(R - rotation) < 1e-6


def test_the_schedule_sends_each_goal_once_when_its_time_has_come(tmp_path):
    goals = demo_goals.read_goals(_file(
        tmp_path, '- {at: 0, joints: {cart: 0.5}}\n- {at: 1.5, position: [0, 0, 0]}\n'))
    sent = []
    schedule = demo_goals.GoalSchedule(goals, sent.append)
    assert schedule.topics == {'goal_joints', 'goal_pose'}
    assert schedule.due(0.02) == 1 and schedule.due(1.0) == 0
    assert schedule.due(1.6) == 1 and schedule.due(5.0) == 0
    assert [g.kind for g in sent] == ['joints', 'pose'] and schedule.sent_at == [0.02, 1.6]


def test_the_summary_line_of_the_goals():
    goals = [{'reached': True, 'time_to_reach_s': 0.84, 'position_error_m': 0.0012,
              'orientation_error_rad': None},
             {'reached': False, 'time_to_reach_s': None, 'position_error_m': 0.02,
              'orientation_error_rad': 0.1}]
    text = demo.format_summary({'goals': goals, 'goal_latency_ms_p99': 61.25})
    assert '               goals: 1 of 2 reached: in 0.84 s (1.2 mm); not reached (20.0 mm, ' \
        '0.100 rad)' in text
    assert 'goal to replan p99: 61.2 ms' in text
    timed = demo_goals.with_times(goals, demo_goals.read_goals(SHIPPED)[:2])
    assert [g['at_s'] for g in timed] == [0.0, 3.5] and 'at_s' not in goals[0]
