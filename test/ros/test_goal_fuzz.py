"""The harness's bad goals (no node): each kind is refused by the planner's own readers
and checks, for the reason it names; a good goal built the same way is taken."""
from __future__ import annotations

import random

import pytest

from i2c_ros import tasks
from i2c_ros.planner.goal_messages import goal_from_joints, goal_from_pose
from i2c_ros.planner.goals import GoalError, check_goal, pose_goal
from i2c_ros.ros.goal_fuzz import KINDS, bad_goal, kinds_for
from i2c_ros.wire import names

REASONS = {'non_finite_position': 'finite', 'non_finite_orientation': 'finite',
           'non_unit_quaternion': 'unit quaternion',
           'orientation_without_feature': 'no orientation goal',
           'unknown_frame': 'cannot be transformed', 'beyond_reach': 'reach',
           'unknown_joint': 'unknown goal joints', 'missing_joint': 'missing',
           'duplicate_joint': 'twice', 'length_mismatch': 'must match|none or one',
           'non_finite_joint': 'finite', 'outside_limits': 'outside its limits',
           'velocity_beyond_limit': 'beyond its limit'}


@pytest.fixture(scope='module')
def ur5() -> tasks.Task:
    return tasks.make('ur5_reach')


def _refusal(task: tasks.Task, topic: str, msg) -> str:
    read = goal_from_pose if topic == names.GOAL_POSE_TOPIC else goal_from_joints
    try:
        check_goal(task, read(msg))
    except GoalError as error:
        return str(error)
    return ''


@pytest.mark.parametrize('kind', KINDS)
def test_each_kind_is_refused_for_its_reason(ur5, kind):
    import re
    rng = random.Random(kind)
    for _ in range(20):
        topic, msg = bad_goal(ur5, kind, rng, 1)
        reason = _refusal(ur5, topic, msg)
        assert reason, f'{kind}: the planner would take {msg}'
        assert '\n' not in reason
        assert re.search(REASONS[kind], reason), (kind, reason)


def test_an_orientation_is_bad_only_for_a_task_without_the_feature(ur5):
    assert 'orientation_without_feature' in kinds_for(ur5)
    oriented = tasks.make('ur5_reach', {'orientation_weight': 100.0})
    assert 'orientation_without_feature' not in kinds_for(oriented)
    rng = random.Random(0)
    for kind in kinds_for(oriented):
        topic, msg = bad_goal(oriented, kind, rng, 1)
        assert _refusal(oriented, topic, msg), kind


def test_the_good_goal_next_to_them_is_taken(ur5):
    check_goal(ur5, pose_goal([0.45, 0.20, 0.35], None, ur5.arm.base_frame))
    with pytest.raises(ValueError, match='has no robot model'):
        bad_goal(tasks.pendulum(), 'beyond_reach', random.Random(0), 1)
    with pytest.raises(ValueError, match='unknown bad-goal kind'):
        bad_goal(ur5, 'nonsense', random.Random(0), 1)
