"""The example arms plan their reach; stiff joints are named in one line."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('pinocchio')
pytest.importorskip('example_robot_data')

from i2c_ros import tasks  # noqa: E402
from i2c_ros.evaluation.robot_sweep import REACHED, final_error, rollout, sweep_one  # noqa: E402
from i2c_ros.solver import i2c as i2c_module  # noqa: E402
from i2c_ros.solver.constants import NOT_PD, SolverError  # noqa: E402
from i2c_ros.solver.i2c import I2C  # noqa: E402
from i2c_ros.tasks.robots import load_robot  # noqa: E402
from i2c_ros.tasks.robots.arms import ARMS, REACH, arm_reach, start_position  # noqa: E402
from i2c_ros.tasks.stiffness import check_step, failure_hint, fastest_joint  # noqa: E402
from i2c_ros.tasks.validation import TaskError  # noqa: E402

FAST = dict(inference='linearize', mode='feedback', schedule='expert')


def _reaches(task: tasks.Task, iterations: int = 40, **options: object) -> float:
    sol = I2C(task, **{**FAST, **options}).solve(iterations=iterations)  # type: ignore[arg-type]
    return final_error(task, rollout(task, sol.policy, task.x0))


@pytest.mark.parametrize('arm', list(ARMS))
def test_every_example_arm_plans_its_reach(arm: str) -> None:
    """Through Pinocchio's Python path (no C compile): 40 linearised feedback iterations."""
    task = arm_reach(arm, compiled=False)
    target = task.z_target[task.target_position_index:][:3]
    assert np.linalg.norm(target - start_position(arm)) == pytest.approx(REACH)
    assert _reaches(task) < REACHED


@pytest.mark.parametrize('arm,planned', [('panda', 9), ('z1', 7)])
def test_arms_plan_with_their_grippers_too(arm: str, planned: int) -> None:
    """The fingers (15 g, 100 N) and the z1's gripper in the state: no covariance breaks."""
    task = arm_reach(arm, planned_joints=None, compiled=False)
    assert task.nu == planned and not task.locked_joints
    assert _reaches(task) < REACHED


def test_panda_with_locked_fingers_plans_compiled_with_the_default_schedule() -> None:
    """Seven arm joints planned, the fingers locked, the solver's defaults, linearisation."""
    row = sweep_one('panda', iterations=100, timing_runs=0, inference='linearize')
    assert row['reached'], row
    assert row['locked'] == ['panda_finger_joint1', 'panda_finger_joint2']


def test_the_shipped_double_pendulum_solves_with_linearisation() -> None:
    """The expert schedules' closed-loop priors contract part of its state to a variance
    at the rounding level of the rest: the prediction needs its floor."""
    sol = I2C(tasks.make('double_pendulum'), inference='linearize').solve(iterations=100)
    assert np.isfinite(sol.expected_cost)


def test_the_ur3_arm_is_the_ur3() -> None:
    """example-robot-data's name 'ur3' loads the UR5's URDF; the arm table has the UR3's."""
    from i2c_ros.tasks.robots.arms import _source

    ur3 = load_robot(_source(ARMS['ur3'].robot))
    ur5 = load_robot('ur5')
    assert ur3.joint_names == ur5.joint_names
    assert ur3.inertia[:, 0].sum() == pytest.approx(8.63)  # kg; the UR5's: 16.99
    assert load_robot('ur3').digest == ur5.digest  # the upstream mapping


def test_check_step_names_the_fingers_of_an_unlocked_panda() -> None:
    """Explicit damping, as the URDF gives it: 15 g fingers at 100 N, 6.7e3 m/s^2."""
    task = arm_reach('panda', planned_joints=None, implicit_damping=False, compiled=False)
    speed = fastest_joint(task)
    assert speed is not None and speed.joint.startswith('panda_finger_joint')
    assert speed.prismatic and 6.0e3 < speed.acceleration < 7.5e3
    with pytest.raises(TaskError) as error:
        check_step(task, max_ratio=100.0)
    text = str(error.value)
    assert '\n' not in text and 'panda_finger_joint' in text and 'm/s^2' in text
    assert 'lock it' in text and 'armature' in text and 'lower dt' in text
    locked = arm_reach('panda', implicit_damping=False, compiled=False)
    check_step(locked, max_ratio=100.0)  # the arm joints alone: panda_joint7, about 14
    assert fastest_joint(locked).joint == 'panda_joint7'  # type: ignore[union-attr]


def test_armature_slows_the_fastest_joint() -> None:
    light = arm_reach('kinova', compiled=False)
    heavy = arm_reach('kinova', compiled=False, armature=0.05)
    a, b = fastest_joint(light), fastest_joint(heavy)
    assert a is not None and b is not None and b.acceleration < a.acceleration / 10


def test_an_estep_failure_names_the_fastest_joint(monkeypatch: pytest.MonkeyPatch) -> None:
    task = arm_reach('panda', planned_joints=None, implicit_damping=False)
    monkeypatch.setattr(i2c_module, 'em_compiled', lambda *args: (NOT_PD, 3))
    with pytest.raises(SolverError) as error:
        I2C(task, inference='linearize', mode='feedback', schedule='expert').solve(5)
    text = str(error.value)
    assert text.startswith('E-step failed at iteration 3: a covariance lost positive')
    assert '\n' not in text and 'panda_finger_joint' in text
    assert failure_hint(tasks.make('pendulum')) == ''
