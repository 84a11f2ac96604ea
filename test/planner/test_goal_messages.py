"""Goals read from message-shaped objects (no ROS needed)."""
from __future__ import annotations

from types import SimpleNamespace as Ns

import numpy as np
import pytest

from i2c_ros.planner.goal_messages import goal_from_joints, goal_from_pose
from i2c_ros.planner.goals import GoalError


def _pose(q: tuple[float, float, float, float], frame: str = 'world') -> Ns:
    return Ns(header=Ns(frame_id=frame),
              pose=Ns(position=Ns(x=0.1, y=0.2, z=0.3),
                      orientation=Ns(x=q[0], y=q[1], z=q[2], w=q[3])))


def test_a_pose_with_a_zero_quaternion_has_no_orientation() -> None:
    goal = goal_from_pose(_pose((0.0, 0.0, 0.0, 0.0)))
    assert goal.kind == 'pose' and goal.orientation is None and goal.frame_id == 'world'
    assert np.allclose(goal.position, [0.1, 0.2, 0.3])  # type: ignore[arg-type]


def test_a_pose_keeps_its_quaternion() -> None:
    goal = goal_from_pose(_pose((0.0, 1.0, 0.0, 0.0)))
    assert np.allclose(goal.orientation, [0.0, 1.0, 0.0, 0.0])  # type: ignore[arg-type]


def test_joints_by_name_with_and_without_velocities() -> None:
    goal = goal_from_joints(Ns(name=['a', 'b'], position=[1.0, 2.0], velocity=[]))
    assert goal.kind == 'joints' and dict(goal.joints) == {'a': 1.0, 'b': 2.0}
    assert goal.velocities is None
    goal = goal_from_joints(Ns(name=['a'], position=[1.0], velocity=[0.5]))
    assert dict(goal.velocities or {}) == {'a': 0.5}


@pytest.mark.parametrize(('msg', 'reason'), [
    (Ns(name=['a', 'b'], position=[1.0], velocity=[]), 'names and 1 positions'),
    (Ns(name=['a'], position=[1.0], velocity=[1.0, 2.0]), 'velocities'),
    (Ns(name=['a', 'a'], position=[1.0, 2.0], velocity=[]), 'twice'),
])
def test_malformed_joints_goals_are_one_line(msg: Ns, reason: str) -> None:
    with pytest.raises(GoalError, match=reason):
        goal_from_joints(msg)
