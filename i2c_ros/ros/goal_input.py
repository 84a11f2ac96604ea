"""The planner's goal topics: ``goal_pose`` and ``goal_joints`` to the next replan's targets.

:class:`GoalInput` subscribes, on the planning node, to ``goal_pose``
(``geometry_msgs/PoseStamped``: the end-effector frame's target, ``frame_id`` the URDF's
root link or empty, an all-zero quaternion for none) and ``goal_joints``
(``sensor_msgs/JointState``: positions by name, velocities optional), both relative (they
follow the namespace), reliable keep last 1 (:data:`~i2c_ros.ros.qos.GOAL_QOS`, a goal
replaces the one before; overridable by ``qos_overrides.*``). Its callbacks run in the
planning callback group, so a goal is never taken in the middle of a replan: the replan
after it is the first to use it. Each message becomes a :class:`~i2c_ros.planner.goals.Goal`
(:mod:`i2c_ros.planner.goal_messages`), is checked and handed to
:meth:`~i2c_ros.planner.receding_horizon.RecedingHorizon.set_goal` with the newest accepted
state (the inverse kinematics' seed; before the first state the task's ``x0``): it takes
effect at the next replan, warm-started, and until then the current plan answers the
states, so the command does not jump. A refused goal (each reason of
:func:`~i2c_ros.planner.goals.check_goal`: non-finite values, a non-unit quaternion,
unknown or missing joints, positions outside the limits, a point beyond reach, a frame
other than the base, a task without that kind of goal) is one throttled warning line with
the reason and a count (``rejected_goals``); the previous goal stays.

The status (:meth:`GoalInput.status_values`) carries the active goal as text (``goal``:
before any goal, the task's own target, ``task: ...``), its error at the newest state
(``goal_error_m``, ``goal_error_rad``; NaN where not defined), ``goal_reached``
(within ``goal_tolerance_m`` and ``goal_tolerance_rad``), the counts (``goals``,
``rejected_goals``, in the planner's counters) and the time from a goal's arrival to the
end of the first replan that used it (:data:`GOAL_LATENCY_MS_P50`,
:data:`GOAL_LATENCY_MS_P99`, over the run).
"""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState

from i2c_ros.planner.goal_messages import goal_from_joints, goal_from_pose
from i2c_ros.planner.goals import Goal, goal_error, goal_reached, joints_goal, pose_goal
from i2c_ros.planner.receding_horizon import RecedingHorizon
from i2c_ros.ros.latency import LatencyHistogram
from i2c_ros.ros.qos import GOAL_QOS, OVERRIDES
from i2c_ros.tasks import Task
from i2c_ros.tasks.robots.kinematics import Arm
from i2c_ros.wire import names

GOAL_LATENCY_MS_P50 = names.GOAL_LATENCY_MS_P50
GOAL_LATENCY_MS_P99 = names.GOAL_LATENCY_MS_P99
"""Status keys: a goal's arrival to the end of the first replan that used it, ms."""

GOAL_COUNTERS = (names.GOALS_ACCEPTED, names.REJECTED_GOALS)
"""The planner counters this module keeps."""

Warn = Callable[[str, str], None]
State = Callable[[], 'np.ndarray | None']


def task_goal(task: Task) -> Goal | None:
    """The goal a URDF task was built with (its point and rotation, else its posture).

    ``None`` for the other tasks (their targets are no goal of the goal topics).
    """
    arm = task.arm
    if not isinstance(arm, Arm):
        return None
    k = arm.position_index
    if arm.joint >= 0 and k is not None:
        return pose_goal(task.zT_target[k:k + 3], task.target_orientation)
    return joints_goal({name: float(task.zT_target[i]) for name, i, _ in task.goal_joints})


def describe(goal: Goal | None) -> str:
    """``goal`` as short text for the status and the log."""
    if goal is None:
        return "the task's target"
    if goal.kind == 'pose':
        text = 'pose ' + _numbers(goal.position)
        if goal.orientation is not None:
            text += ' orientation ' + _numbers(goal.orientation)
        return text + (f' in {goal.frame_id}' if goal.frame_id else '')
    return 'joints ' + ', '.join(f'{name} {value:.3f}' for name, value in goal.joints.items())


def _numbers(values: Any) -> str:
    return '[' + ', '.join(f'{float(v):.3f}' for v in values) + ']'


class GoalInput:
    """The goal subscriptions of a configured planner (module docstring).

    ``state()``: the newest accepted state, or ``None``; ``counters``: the planner's,
    updated here (:data:`GOAL_COUNTERS`).
    """

    def __init__(self, node: Node, planner: RecedingHorizon, state: State,
                 counters: dict[str, int], warn: Warn, group: CallbackGroup) -> None:
        self.node, self.planner, self.state = node, planner, state
        self.counters, self.warn = counters, warn
        on_pose: Any = self.on_pose
        on_joints: Any = self.on_joints
        self.subscriptions = [
            node.create_subscription(PoseStamped, names.GOAL_POSE_TOPIC, on_pose, GOAL_QOS,
                                     callback_group=group, qos_overriding_options=OVERRIDES),
            node.create_subscription(JointState, names.GOAL_JOINTS_TOPIC, on_joints,
                                     GOAL_QOS, callback_group=group,
                                     qos_overriding_options=OVERRIDES)]
        self.active: Goal | None = task_goal(planner.base_task)
        self.own = True
        """Whether :attr:`active` is the task's own target (no goal taken yet)."""
        self._waiting: tuple[Goal, float] | None = None
        self.latency_ms = LatencyHistogram()

    def on_pose(self, msg: PoseStamped) -> None:
        """Take a ``goal_pose`` message (module docstring)."""
        self._take(goal_from_pose, msg)

    def on_joints(self, msg: JointState) -> None:
        """Take a ``goal_joints`` message (module docstring)."""
        self._take(goal_from_joints, msg)

    def _take(self, read: Callable[[Any], Goal], msg: Any) -> None:
        arrived = time.monotonic()
        x = self.state()
        try:
            goal = read(msg)
            self.planner.set_goal(goal, self.planner.base_task.x0 if x is None else x)
        except (ValueError, np.linalg.LinAlgError) as error:  # GoalError is a ValueError
            self.counters[names.REJECTED_GOALS] += 1
            self.warn('goal', f'refused a goal: {error}; control continues on '
                      f'{describe(self._latest())} '
                      f'({self.counters[names.REJECTED_GOALS]} refused so far)')
            return
        self.counters[names.GOALS_ACCEPTED] += 1
        self._waiting = (goal, arrived)
        self.node.get_logger().info(f'goal taken: {describe(goal)}; from the next replan')

    def _latest(self) -> Goal | None:
        return self._waiting[0] if self._waiting is not None else self.active

    def replanned(self) -> None:
        """A replan succeeded: the goal taken before it (if any) is the active one now."""
        waiting, self._waiting = self._waiting, None
        if waiting is None:
            return
        self.active, self.own = waiting[0], False
        self.latency_ms.add((time.monotonic() - waiting[1]) * 1e3)

    def status_values(self, tol_m: float, tol_rad: float) -> dict[str, object]:
        """The goal's part of the planner status (module docstring)."""
        goal, x = self.active, self.state()
        metres, radians = float('nan'), float('nan')
        reached = False
        if goal is not None and x is not None:
            try:
                error = goal_error(self.planner.base_task, goal, x)
            except ValueError:
                error = None
            if error is not None:
                metres = error[0]
                radians = float('nan') if error[1] is None else error[1]
                reached = goal_reached(error, tol_m, tol_rad)
        text = describe(goal)
        return {names.GOAL: f'task: {text}' if self.own and goal is not None else text,
                names.GOAL_ERROR_M: metres, names.GOAL_ERROR_RAD: radians,
                names.GOAL_REACHED: reached,
                GOAL_LATENCY_MS_P50: self.latency_ms.percentile(50),
                GOAL_LATENCY_MS_P99: self.latency_ms.percentile(99)}

    def destroy(self) -> None:
        """Destroy the subscriptions (between two spins of the planning executor)."""
        for subscription in self.subscriptions:
            self.node.destroy_subscription(subscription)
        self.subscriptions = []


__all__ = ['GOAL_COUNTERS', 'GOAL_LATENCY_MS_P50', 'GOAL_LATENCY_MS_P99', 'GoalInput',
           'describe', 'task_goal']
