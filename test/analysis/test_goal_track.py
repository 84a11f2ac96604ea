"""Per-goal figures of a run: reached, time to reach, final errors; refused goals skipped.

The tracks get hand-made states (their times and errors known by construction), and one
synthetic bag written by a third-party writer (``mcap_ros2``) checks that ``i2c-ros
analyze`` routes the recorded ``goal_pose`` and ``goal_joints`` messages to the track.
"""
from __future__ import annotations

import numpy as np
import pytest
from bag_writer import write_bag

from i2c_ros import tasks
from i2c_ros.analysis.goal_track import GoalTrack, goal_lines, recorded_tolerances
from i2c_ros.analysis.track import State
from i2c_ros.planner.goals import joints_goal, pose_goal

CARTPOLE = tasks.cartpole()


def _state(task, t: float, x) -> State:
    return State(int(t * 1e9), t, int(t * 1e9), np.asarray(x, dtype=float), task, t, task.dt)


def _cart(t: float, position: float) -> State:
    return _state(CARTPOLE, t, [position, 0.0, 0.0, 0.0])


def test_a_goal_is_reached_when_it_holds_from_some_state_until_the_next_goal():
    track = GoalTrack(lambda: (0.005, 0.05))
    track.on_state(_cart(0.0, 0.0))  # before any goal: measures nothing
    track.on_goal(0.05, joints_goal({'cart': 0.3}))
    for i, position in enumerate([0.0, 0.2, 0.297, 0.31, 0.298, 0.299]):
        track.on_state(_cart(0.1 + 0.1 * i, position))  # within 5 mm from 0.5 s on
    track.on_goal(0.65, joints_goal({'cart': -0.2}))
    for i, position in enumerate([0.1, -0.1, -0.15]):  # never within
        track.on_state(_cart(0.7 + 0.1 * i, position))
    summary = track.summary()
    first, second = summary['goals']
    assert first['kind'] == 'joints' and first['joints'] == {'cart': 0.3}
    assert first['reached'] is True and first['states'] == 6
    assert first['time_to_reach_s'] == pytest.approx(0.5 - 0.05)
    assert first['position_error_m'] == pytest.approx(0.001)
    assert first['orientation_error_rad'] is None  # a cart: no angle asked
    assert second['reached'] is False and second['time_to_reach_s'] is None
    assert second['position_error_m'] == pytest.approx(0.05)
    assert second['time_s'] == 0.65
    assert summary['goals_refused'] == 0 and summary['goal_latency_ms_p99'] is None
    assert (summary['goal_tolerance_m'], summary['goal_tolerance_rad']) == (0.005, 0.05)


def test_a_goal_left_before_it_held_is_not_reached_and_refused_goals_keep_the_previous():
    track = GoalTrack()
    track.on_goal(0.0, joints_goal({'cart': 0.3}))
    track.on_state(_cart(0.1, 0.3))
    track.on_state(_cart(0.2, 0.0))  # left it: not reached at the end of its time
    track.on_goal(0.25, joints_goal({'no_such_joint': 0.1}))  # refused by the check
    track.on_goal(0.25, None)  # a message that is no goal
    track.on_goal(0.25, pose_goal([0.0, 0.0, 0.0]))  # the cartpole takes no pose goal
    track.on_state(_cart(0.3, 0.0))
    summary = track.summary({'goal_latency_ms_p99': '12.5'})
    (only,) = summary['goals']
    assert only['reached'] is False and only['states'] == 3  # the refused ones changed nothing
    assert summary['goals_refused'] == 3 and summary['goal_latency_ms_p99'] == 12.5
    assert goal_lines(summary)[0] == 'goals: 1 (0 reached, 3 refused; tolerances 0.005 m, ' \
        '0.05 rad)'


def test_a_pose_goal_is_measured_by_the_tool_point_and_the_frame_angle():
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    from i2c_ros.tasks.robots.kinematics import frame_pose, matrix_quaternion

    ur5 = tasks.make('ur5_reach', {'orientation_weight': 100.0})
    q = ur5.x0[:6]
    p, R = frame_pose(ur5, q)
    turned = q.copy()
    turned[5] += 0.02  # the last wrist joint: the tool frame turns 0.02 rad about its axis
    track = GoalTrack()
    track.on_goal(1.0, pose_goal(p + [0.003, 0.0, 0.0], matrix_quaternion(R), 'world'))
    track.on_state(_state(ur5, 1.5, np.concatenate([turned, np.zeros(6)])))
    track.on_state(_state(ur5, 2.0, ur5.x0))
    track.on_goal(2.2, pose_goal(p + [0.1, 0.0, 0.0]))  # position only
    track.on_state(_state(ur5, 2.5, ur5.x0))
    track.on_goal(2.6, pose_goal(p, [0.0, 0.0, 0.0, 2.0]))  # not a unit quaternion: refused
    track.on_goal(2.6, pose_goal(p, frame_id='elsewhere'))  # a frame it cannot transform
    summary = track.summary()
    first, second = summary['goals']
    assert first['reached'] is True and first['time_to_reach_s'] == pytest.approx(0.5)
    assert first['position_error_m'] == pytest.approx(0.003, abs=1e-9)
    assert first['orientation_error_rad'] == pytest.approx(0.0, abs=1e-6)
    assert first['orientation'] == pytest.approx(list(matrix_quaternion(R)))
    assert first['frame_id'] == 'world'
    assert second['orientation'] is None and second['orientation_error_rad'] is None
    assert second['position_error_m'] == pytest.approx(0.1, abs=1e-9)
    assert second['reached'] is False and summary['goals_refused'] == 2
    # the angle: the first state was 0.02 rad off, beyond no tolerance of 0.05 rad
    early = GoalTrack(lambda: (0.005, 0.01))
    early.on_goal(1.0, pose_goal(p, matrix_quaternion(R)))
    early.on_state(_state(ur5, 1.5, np.concatenate([turned, np.zeros(6)])))
    (goal,) = early.summary()['goals']
    assert goal['orientation_error_rad'] == pytest.approx(0.02, abs=1e-6)
    assert goal['reached'] is False


def test_the_tolerances_come_from_the_recorded_planner_parameters():
    recorded = {'i2c_ros.planner_parameters': {'goal_tolerance_m': '0.002',
                                               'goal_tolerance_rad': '0.1'}}
    assert recorded_tolerances(recorded) == (0.002, 0.1)
    assert recorded_tolerances({}) == (0.005, 0.05)


def _header(t: float, frame: str = '') -> dict:
    ns = int(1e9 + t * 1e9)
    return {'stamp': {'sec': ns // 10**9, 'nanosec': ns % 10**9}, 'frame_id': frame}


def test_analyze_reports_each_recorded_goal_of_a_bag(tmp_path):
    """Recorded goal messages reach the track through the bag pass (one refused)."""
    from i2c_ros.analysis.analyze import analyze_bag

    joint_state = 'sensor_msgs/msg/JointState'
    cart = ['cart', 'pole']
    events = []
    for i in range(40):
        t = 0.05 * i
        position = 0.0 if t < 0.5 else min(0.25, 0.25 * (t - 0.5) / 0.5)
        events.append((t, 'state', joint_state, {
            'header': _header(t), 'name': cart, 'position': [position, 0.0],
            'velocity': [0.0, 0.0], 'effort': []}))
    events.append((0.3, 'goal_joints', joint_state, {
        'header': _header(0.3), 'name': ['cart'], 'position': [0.25], 'velocity': [],
        'effort': []}))
    events.append((0.4, 'goal_joints', joint_state, {  # two names, one position: no goal
        'header': _header(0.4), 'name': cart, 'position': [0.1], 'velocity': [],
        'effort': []}))
    events.append((0.45, 'goal_pose', 'geometry_msgs/msg/PoseStamped', {  # cartpole: refused
        'header': _header(0.45, 'world'), 'pose': {
            'position': {'x': 0.1, 'y': 0.0, 'z': 0.0},
            'orientation': {'x': 0.0, 'y': 0.0, 'z': 0.0, 'w': 0.0}}}))
    events.sort(key=lambda e: e[0])
    bag = tmp_path / 'goals.mcap'
    write_bag(bag, events, {'task': '"cartpole"'})
    summary = analyze_bag(bag).summary
    (goal,) = summary['goals']
    assert goal['kind'] == 'joints' and goal['time_s'] == pytest.approx(0.3)
    assert goal['reached'] is True
    assert goal['time_to_reach_s'] == pytest.approx(1.0 - 0.3, abs=1e-9)  # at 0.25 from 1.0 s
    assert goal['position_error_m'] == pytest.approx(0.0, abs=1e-12)
    assert summary['goals_refused'] == 2
    assert not [w for w in summary['warnings'] if 'goal' in w]


def test_the_report_has_a_row_per_goal():
    from i2c_ros.analysis.report import render_html
    from i2c_ros.analysis.result import Analysis, Series

    goals = [{'kind': 'pose', 'time_s': 0.5, 'reached': True, 'time_to_reach_s': 0.84,
              'position_error_m': 0.0012, 'orientation_error_rad': None}]
    page = render_html(Analysis(summary={'goals': goals}, series=Series()), {})
    table = page[page.index('<table id="goals">'):]
    table = table[:table.index('</table>')]
    assert table.count('<tr>') == 2 and '<td>1 (pose)</td>' in table
    assert '<td class="num">0.84</td>' in table and '<td class="num">-</td>' in table
    assert '<table id="goals">' not in render_html(Analysis(summary={}, series=Series()), {})
