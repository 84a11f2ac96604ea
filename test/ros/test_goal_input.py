"""The goal topics' helpers: the task's own goal and the status text (no node)."""
from __future__ import annotations

from i2c_ros import tasks
from i2c_ros.planner.goals import joints_goal, pose_goal
from i2c_ros.ros.goal_input import describe, task_goal


def test_a_urdf_task_s_own_target_is_its_goal_and_other_tasks_have_none():
    ur5 = tasks.make('ur5_reach')
    goal = task_goal(ur5)
    assert goal is not None and goal.kind == 'pose' and goal.orientation is None
    assert describe(goal) == 'pose [0.450, 0.250, 0.450]'
    assert task_goal(tasks.pendulum()) is None
    assert task_goal(tasks.make('cartpole')) is None


def test_the_status_text_is_short():
    assert describe(None) == "the task's target"
    assert describe(pose_goal([0.4, 0.2, 0.5], [0.0, 0.0, 0.0, 1.0], 'world')) == \
        'pose [0.400, 0.200, 0.500] orientation [0.000, 0.000, 0.000, 1.000] in world'
    assert describe(joints_goal({'a': 0.1, 'b': -0.25})) == 'joints a 0.100, b -0.250'
