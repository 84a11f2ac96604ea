"""The MuJoCo plant of an MJCF task: the same file, motors in torque units, locked joints."""
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip('mujoco', reason='the MuJoCo plant needs pip install mujoco==4.0.0')
pytest.importorskip('pinocchio')

from i2c_ros import tasks  # noqa: E402
from i2c_ros.engines.agreement import one_step_error  # noqa: E402
from i2c_ros.engines.mjcf_model import mjcf_model  # noqa: E402
from i2c_ros.engines.mujoco_import import PlantError  # noqa: E402
from i2c_ros.engines.mujoco_plant import mujoco_plant  # noqa: E402
from i2c_ros.tasks.robots.shipped import ARM3_MJCF  # noqa: E402

TILTED = '''<mujoco model="tilted"><compiler angle="degree"/><option gravity="0 -3 -9"/>
<worldbody><body name="a" euler="20 -30 10"><joint name="j1" axis="1 1 0" range="-170 170"
damping="0.2"/><inertial pos="0.1 0 0.1" mass="1" diaginertia="0.01 0.015 0.008"/>
<body name="b" pos="0.1 0.05 0.2" euler="0 45 0"><joint name="j2" axis="0 1 0" armature="0.02"/>
<inertial pos="0 0.02 0.1" quat="0.9 0.1 0.3 0" mass="0.5" diaginertia="0.005 0.004 0.002"/>
<body name="c" pos="0 0 0.2" axisangle="1 0 0 30"><joint name="j3" type="slide" axis="0 0 1"/>
<inertial pos="0 0 0.05" mass="0.2" diaginertia="0.001 0.001 0.001"/></body></body></body>
</worldbody><actuator><motor joint="j1" gear="3" ctrlrange="-2 2"/>
<motor joint="j2" ctrlrange="-4 4"/><motor joint="j3" ctrlrange="-5 5"/></actuator></mujoco>'''


@pytest.fixture(scope='module')
def arm():
    return tasks.make('mjcf_arm_reach')


def test_the_plant_compiles_the_tasks_own_file_with_motors_in_torque_units(arm):
    plant = mujoco_plant(arm)
    assert plant.model.nv == 3 and plant.model.nu == 3
    np.testing.assert_array_equal(plant.model.actuator_gear[:, 0], [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(plant.model.actuator_ctrlrange[:, 1], [4.0, 12.0, 6.0])
    raw = mujoco.MjModel.from_xml_path(str(ARM3_MJCF))
    np.testing.assert_array_equal(plant.model.body_mass, raw.body_mass)
    np.testing.assert_array_equal(plant.model.dof_damping, raw.dof_damping)
    np.testing.assert_array_equal(plant.model.dof_armature, raw.dof_armature)
    # the file's motor with gear 10 and ctrl 0.5 gives the plant's torque of 5
    data = mujoco.MjData(raw)
    data.ctrl[:] = [0.0, 0.5, 0.0]
    mujoco.mj_step(raw, data, nstep=plant.substeps)
    x = plant.step(np.zeros(6), np.array([0.0, 5.0, 0.0]), noisy=False)
    np.testing.assert_allclose(x, np.concatenate([data.qpos, data.qvel]), atol=1e-12)


def test_one_euler_step_of_dt_is_the_planners_step_so_the_robot_is_the_same(arm):
    """Without Coulomb friction (which MuJoCo solves exactly and the planner smooths)."""
    task = tasks.make('mjcf_arm_reach', {'friction': 0.0})
    result = one_step_error(task, mujoco_plant(task, timestep=task.dt, integrator_name='euler'),
                            n=200, input_scale=0.05, speed=1.0)
    assert result.p99.max() < 1e-9, result.summary()
    with_friction = one_step_error(arm, mujoco_plant(arm, timestep=arm.dt,
                                                     integrator_name='euler'),
                                   n=200, input_scale=0.05, speed=1.0)
    assert with_friction.p99.max() > 1e-4  # the planner's tanh friction is not MuJoCo's


def test_the_mjcf_arm_one_step_error_against_the_planners_model_is_small(arm):
    """Measured (10 substeps of implicitfast, 1000 draws, 10 % of the effort range, dt 0.02):
    p99 0.011 rad (elbow) in positions, 0.086 rad/s (elbow) in velocities."""
    result = one_step_error(arm, mujoco_plant(arm), input_scale=0.1)
    assert result.p99[:3].max() < 0.02 and result.p99[3:].max() < 0.15, result.summary()
    assert 1e-4 < result.median.max() < 0.02


def test_pinocchio_reads_degrees_euler_angles_and_slides_as_mujoco_does(tmp_path: Path):
    path = tmp_path / 'tilted.xml'
    path.write_text(TILTED)
    task = tasks.make('urdf', {'mjcf': str(path), 'dt': 0.01, 'friction': 0.0})
    assert task.joint_kinds == ('revolute', 'revolute', 'prismatic')
    np.testing.assert_allclose(task.u_max, [6.0, 4.0, 5.0])
    np.testing.assert_allclose(task.position_limits[0], np.radians([-170.0, 170.0]))
    np.testing.assert_array_equal(task.arm.robot.gravity, [0.0, -3.0, -9.0])  # not Pinocchio's
    plant = mujoco_plant(task, timestep=task.dt, integrator_name='euler')
    result = one_step_error(task, plant, n=200, input_scale=0.05, speed=1.0)
    assert result.p99.max() < 1e-9, result.summary()
    locked = tasks.make('urdf', {'mjcf': str(path), 'dt': 0.01, 'friction': 0.0,
                                 'locked_joints': {'j2': 0.4}})
    plant = mujoco_plant(locked, timestep=locked.dt, integrator_name='euler')
    assert (plant.model.nv, plant.model.nu) == (2, 2)
    result = one_step_error(locked, plant, n=200, input_scale=0.05, speed=1.0)
    assert result.p99.max() < 1e-9, result.summary()


def test_a_locked_joint_loses_its_motor_and_is_welded(arm):
    task = tasks.make('mjcf_arm_reach', {'friction': 0.0, 'locked_joints': {'shoulder': 0.3}})
    plant = mujoco_plant(task, timestep=task.dt, integrator_name='euler')
    assert (plant.model.nv, plant.model.nu) == (2, 2)
    assert one_step_error(task, plant, n=100, input_scale=0.05, speed=1.0).p99.max() < 1e-9


def test_a_task_not_from_mjcf_has_no_mjcf_model():
    with pytest.raises(PlantError, match='not built from an MJCF file'):
        mjcf_model(tasks.make('pendulum'))
