"""MJCF robots: Pinocchio's model of the file, the motors read from the XML, refusals, a solve."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('pinocchio')

from i2c_ros import tasks  # noqa: E402
from i2c_ros.solver.i2c import I2C  # noqa: E402
from i2c_ros.tasks.robots.mjcf import load_mjcf  # noqa: E402
from i2c_ros.tasks.robots.shipped import ARM3_MJCF, mjcf_arm_reach  # noqa: E402
from i2c_ros.tasks.validation import TaskError  # noqa: E402

BODY = '''<body name="a"><joint name="j1" {j1}/><inertial pos="0 0 0.1" mass="1"
  diaginertia="0.01 0.01 0.001"/><body name="b" pos="0 0 0.2"><joint name="j2" axis="0 1 0"/>
  <inertial pos="0 0 0.1" mass="0.5" diaginertia="0.005 0.005 0.001"/>{inner}</body></body>'''


def mjcf(tmp_path: Path, motors: str = '<motor joint="j1" ctrlrange="-1 1"/>'
         '<motor joint="j2" ctrlrange="-2 2"/>', j1: str = 'axis="0 1 0"', inner: str = '',
         extra: str = '', defaults: str = '', compiler: str = '') -> str:
    """A two-link MJCF file with the given motors, first joint, parts and defaults."""
    text = (f'<mujoco model="two"><compiler angle="radian" {compiler}/>{defaults}<worldbody>'
            f'{BODY.format(j1=j1, inner=inner)}</worldbody>{extra}'
            f'<actuator>{motors}</actuator></mujoco>')
    path = tmp_path / 'two.xml'
    path.write_text(text)
    return str(path)


def one_line(error: pytest.ExceptionInfo[TaskError]) -> str:
    text = str(error.value)
    assert len(text.splitlines()) == 1, text
    return text


def test_the_shipped_arm_is_read_with_its_defaults_class_and_motors() -> None:
    robot = load_mjcf(str(ARM3_MJCF))
    assert robot.joint_names == robot.motors == ('base_yaw', 'shoulder', 'elbow')
    assert robot.kinds == ('revolute',) * 3
    np.testing.assert_array_equal(robot.effort, [4.0, 12.0, 6.0])  # ctrl, ctrl x gear, force
    np.testing.assert_array_equal(robot.damping, [0.05, 0.05, 0.03])  # the elbow overrides
    np.testing.assert_array_equal(robot.armature, [0.01] * 3)
    np.testing.assert_array_equal(robot.friction, [0.02] * 3)
    np.testing.assert_array_equal(robot.lower, [-3.0, -2.5, -2.6])
    np.testing.assert_allclose(robot.gravity, [0.0, 0.0, -9.81])
    task = mjcf_arm_reach()
    assert task.name == 'mjcf_arm_reach' and task.actuated_joints == robot.joint_names
    np.testing.assert_array_equal(task.u_max, [4.0, 12.0, 6.0])


@pytest.mark.parametrize(('motors', 'j1', 'defaults', 'compiler', 'effort'), [
    ('<motor joint="j1" ctrlrange="-3 5"/>', '', '', '', 3.0),
    ('<motor joint="j1" ctrlrange="-1 1" gear="-7"/>', '', '', '', 7.0),
    ('<motor joint="j1" ctrlrange="-10 10" forcerange="-2.5 2.5"/>', '', '', '', 2.5),
    ('<motor joint="j1" ctrlrange="-10 10"/>', 'actuatorfrcrange="-1.5 1.5"', '', '', 1.5),
    ('<motor joint="j1" class="m"/>', '', '<default><default class="m"><motor gear="2" '
     'ctrlrange="-4 4"/></default></default>', '', 8.0),
    ('<motor joint="j1" ctrlrange="-1 1" ctrllimited="false" forcerange="-9 9"/>', '', '', '',
     9.0),
    ('<motor joint="j1" ctrlrange="-1 1" ctrllimited="true" forcerange="-9 9"/>', '', '',
     'autolimits="false"', 1.0),
    ('<motor joint="j1" ctrlrange="-1 1" forcerange="-9 9" forcelimited="true"/>', '', '',
     'autolimits="false"', 9.0),
])
def test_effort_limits_come_from_ctrlrange_gear_forcerange_and_the_joint(
        tmp_path: Path, motors: str, j1: str, defaults: str, compiler: str,
        effort: float) -> None:
    path = mjcf(tmp_path, motors + '<motor joint="j2" ctrlrange="-2 2" ctrllimited="true"/>',
                j1=f'axis="0 1 0" {j1}', defaults=defaults, compiler=compiler)
    np.testing.assert_array_equal(load_mjcf(path).effort, [effort, 2.0])


def test_a_motor_without_any_limit_needs_u_max(tmp_path: Path) -> None:
    path = mjcf(tmp_path, '<motor joint="j1"/><motor joint="j2" ctrlrange="-2 2"/>')
    with pytest.raises(TaskError) as error:
        tasks.make('urdf', {'mjcf': path})
    assert "['j1'] have no effort limit in the MJCF; give u_max" in one_line(error)
    np.testing.assert_array_equal(tasks.make('urdf', {'mjcf': path, 'u_max': 3.0}).u_max,
                                  [3.0, 3.0])


@pytest.mark.parametrize(('change', 'message'), [
    ({'inner': '<body><freejoint/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>'},
     'a <freejoint>'),
    ({'j1': 'type="ball"'}, "joint 'j1' is a ball joint"),
    ({'j1': 'axis="0 1 0"/><joint name="j0" axis="1 0 0"'}, "body 'a' has several joints"),
    ({'j1': 'class="f"', 'defaults': '<default><default class="f"><joint type="free"/>'
      '</default></default>'}, "joint 'j1' is a free joint"),
    ({'extra': '<tendon><fixed name="t"><joint joint="j1" coef="1"/></fixed></tendon>'},
     "tendon 't'"),
    ({'extra': '<equality><joint name="e" joint1="j1" joint2="j2"/></equality>'},
     "equality 'e'"),
    ({'motors': '<position name="p" joint="j1" kp="10"/><motor joint="j2"/>'},
     "actuator 'p' is a <position>"),
    ({'motors': '<general name="g" joint="j1"/><motor joint="j2"/>'},
     "actuator 'g' is a <general>"),
    ({'motors': '<motor name="m" tendon="t"/>'}, "motor 'm' drives ['tendon']"),
    ({'motors': '<motor joint="j1"/><motor joint="j1"/>'}, "joint 'j1' has two motors"),
    ({'motors': '<motor joint="j1" ctrlrange="-1 1"/>'}, "joints ['j2'] have no <motor>"),
    ({'motors': '<motor joint="j1" ctrlrange="0 1"/><motor joint="j2"/>'},
     "ctrlrange '0 1' does not contain 0"),
    ({'j1': 'axis="0 1 0" stiffness="3"'}, "joint 'j1' has a spring"),
    ({'extra': '<include file="other.xml"/>'}, '<include> is not read'),
])
def test_what_cannot_be_mapped_is_refused_in_one_line(tmp_path: Path, change: dict[str, str],
                                                      message: str) -> None:
    with pytest.raises(TaskError) as error:
        tasks.make('urdf', {'mjcf': mjcf(tmp_path, **change), 'u_max': 1.0})
    assert message in one_line(error)


@pytest.mark.parametrize(('args', 'message'), [
    ({'mjcf': '/nonexistent/arm.xml'}, 'no MJCF file'),
    ({'mjcf': str(ARM3_MJCF), 'robot': 'ur5'}, 'give the robot once'),
    ({'mjcf': str(ARM3_MJCF), 'actuated': ['elbow']}, 'the MJCF motors give the actuated'),
    ({'mjcf': 3.0}, 'mjcf needs a string'),
])
def test_bad_mjcf_arguments_are_one_line(args: dict[str, object], message: str) -> None:
    with pytest.raises(TaskError) as error:
        tasks.make('urdf', args)
    assert message in one_line(error)


def test_a_file_that_is_not_mjcf_is_one_line(tmp_path: Path) -> None:
    for text, message in (('<robot name="r"/>', 'not an MJCF file'),
                          ('<mujoco><worldbody>', 'not readable MJCF')):
        path = tmp_path / 'bad.xml'
        path.write_text(text)
        with pytest.raises(TaskError) as error:
            load_mjcf(str(path))
        assert message in one_line(error)


def test_a_joint_without_a_motor_may_be_locked(tmp_path: Path) -> None:
    path = mjcf(tmp_path, '<motor joint="j2" ctrlrange="-2 2"/>')
    task = tasks.make('urdf', {'mjcf': path, 'locked_joints': {'j1': 0.3}})
    assert task.joint_names == task.actuated_joints == ('j2',)
    assert task.locked_joints == ('j1',) and task.arm.robot.mjcf == str(Path(path).resolve())


def test_compiled_and_pinocchio_paths_agree_on_the_mjcf_model() -> None:
    compiled, plain = mjcf_arm_reach(), mjcf_arm_reach(compiled=False)
    rng = np.random.default_rng(4)
    x = np.hstack([rng.uniform(-2.0, 2.0, (16, 3)), rng.normal(0.0, 1.0, (16, 3))])
    u = rng.uniform(-4.0, 4.0, (16, 3))
    np.testing.assert_allclose(compiled.dynamics(x, u), plain.dynamics(x, u), atol=1e-9)
    np.testing.assert_allclose(compiled.phi(x), plain.phi(x), atol=1e-9)
    assert not np.allclose(compiled.dynamics(x, u), compiled.dynamics(x, 0 * u))


def test_the_mjcf_arm_reach_solves_to_its_target() -> None:
    task = mjcf_arm_reach()
    start = np.linalg.norm(task.phi(task.x0[None])[0, 6:9] - task.zT_target[6:9])
    sol = I2C(task, inference='linearize', mode='feedback').solve(iterations=40)
    tip = task.phi(sol.state_mean[-1:])[0, 6:9]
    assert start > 0.2 and np.linalg.norm(tip - task.zT_target[6:9]) < 0.005
    assert sol.expected_cost_history[-1] < 0.9 * sol.expected_cost_history[0]
