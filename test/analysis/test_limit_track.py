"""Joint-limit figures of a run: recorded states past a position limit, the planned violation.

The track gets hand-made states of a cart-pole given position limits (which states are past
a limit is known by construction), and a synthetic UR5 bag written by a third-party writer
(``mcap_ros2``) checks that ``i2c-ros analyze`` (summary, JSON and text) reports them.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from bag_writer import write_bag

from i2c_ros import tasks
from i2c_ros.analysis.limit_track import LimitTrack, limit_lines
from i2c_ros.analysis.track import State, Status

INF = float('inf')
LIMITED_CART = tasks.cartpole().with_options(position_limits=((-0.5, 0.5), (-INF, INF)))


def _state(task: tasks.Task, t: float, x) -> State:
    return State(int(t * 1e9), t, int(t * 1e9), np.asarray(x, dtype=float), task, t, task.dt)


def _planner(value: str) -> Status:
    return Status(0.0, 'i2c_planner', 0, {'planned_violation_max': value})


def test_states_past_a_position_limit_are_counted_once_each_and_per_joint():
    track = LimitTrack()
    for i, cart in enumerate([0.0, 0.5, 0.51, -0.6, 0.2, -0.5]):  # 2 past, 0.5 is at it
        track.on_state(_state(LIMITED_CART, 0.1 * i, [cart, 40.0 * i, 9.0, 9.0]))
    track.on_statuses(1.0, [_planner('0.125'), Status(1.0, 'simulator', 0,
                                                       {'planned_violation_max': '0.9'})])
    track.on_statuses(2.0, [_planner('0.0625'), _planner('nan')])
    summary = track.summary(LIMITED_CART)
    assert summary['joint_limit_violations'] == 2
    assert summary['joint_limit_violations_by_joint'] == {'cart': 2}  # the pole: no limit
    assert summary['planned_violation_max'] == 0.125  # the planner's largest, not the last
    assert limit_lines(summary) == ['joint limits: 2 states past a position limit (cart 2); '
                                    'planned violation max 0.125']


def test_a_task_without_position_limits_has_no_limit_figures():
    track = LimitTrack()
    cartpole = tasks.cartpole()
    track.on_state(_state(cartpole, 0.0, [9.0, 0.0, 0.0, 0.0]))
    track.on_statuses(0.5, [_planner('0.5')])
    summary = track.summary(cartpole)
    assert summary == {'joint_limit_violations': None, 'joint_limit_violations_by_joint': None,
                       'planned_violation_max': None}
    assert limit_lines(summary) == [] and LimitTrack().summary(None) == summary
    within = LimitTrack()
    within.on_state(_state(LIMITED_CART, 0.0, [0.1, 0.0, 0.0, 0.0]))
    assert within.summary(LIMITED_CART) == {'joint_limit_violations': 0,
                                            'joint_limit_violations_by_joint': {},
                                            'planned_violation_max': None}


def _header(t: float) -> dict:
    ns = int(1e9 + t * 1e9)
    return {'stamp': {'sec': ns // 10**9, 'nanosec': ns % 10**9}, 'frame_id': ''}


def test_analyze_reports_the_joint_limit_figures_of_a_ur5_bag(tmp_path):
    """States past the limited reach's shoulder-lift limit (-1.45 rad) and two statuses."""
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    from i2c_ros.analysis.analyze import analyze_bag
    from i2c_ros.commands.analyze import text_summary

    task = tasks.make('ur5_reach_limited')
    lifts = [-1.2, -1.3, -1.44, -1.46, -1.5, -1.45, -1.47, -1.4]  # 3 past, -1.45 at it
    events = []
    for i, lift in enumerate(lifts):
        q = task.x0[:6].copy()
        q[1] = lift
        events.append((0.02 * i, 'state', 'sensor_msgs/msg/JointState', {
            'header': _header(0.02 * i), 'name': list(task.joint_names),
            'position': q.tolist(), 'velocity': [0.0] * 6, 'effort': []}))
    for t, value in ((0.05, '0.31'), (0.12, '0.02')):
        events.append((t, 'diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', {
            'header': _header(t), 'status': [{
                'level': 0, 'name': 'i2c_planner', 'message': 'replanned', 'hardware_id': 'p',
                'values': [{'key': 'planned_violation_max', 'value': value},
                           {'key': 'task', 'value': 'ur5_reach_limited'}]}]}))
    events.sort(key=lambda e: e[0])
    bag = tmp_path / 'limits.mcap'
    write_bag(bag, events, {'task': '"ur5_reach_limited"'})
    analysis = analyze_bag(bag)
    summary = json.loads(analysis.to_json())
    assert summary['task'] == 'ur5_reach_limited'
    assert summary['joint_limit_violations'] == 3
    assert summary['joint_limit_violations_by_joint'] == {'shoulder_lift_joint': 3}
    assert summary['planned_violation_max'] == pytest.approx(0.31)
    assert 'joint limits: 3 states past a position limit (shoulder_lift_joint 3); planned ' \
        'violation max 0.31' in text_summary(analysis.summary).splitlines()
    # the same states against the URDF's own limits (+-2 pi): none past
    plain = analyze_bag(bag, task_name='ur5_reach').summary
    assert plain['joint_limit_violations'] == 0
    assert plain['joint_limit_violations_by_joint'] == {}
