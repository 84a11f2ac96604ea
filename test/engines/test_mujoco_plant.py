"""The MuJoCo plant: state mapping, stepping, agreement with the planner's model, errors."""
import numpy as np
import pytest

mujoco = pytest.importorskip('mujoco', reason='the MuJoCo plant needs pip install mujoco==4.0.0')

from i2c_ros import tasks  # noqa: E402
from i2c_ros.engines.agreement import one_step_error  # noqa: E402
from i2c_ros.engines.mujoco_import import PlantError  # noqa: E402
from i2c_ros.engines.mujoco_plant import mujoco_plant, substeps  # noqa: E402
from i2c_ros.engines.toys import TOYS  # noqa: E402


@pytest.fixture(scope='module')
def ur5():
    return tasks.make('ur5_reach')


def test_state_round_trip_maps_joints_by_name(ur5):
    plant = mujoco_plant(ur5)
    x = np.arange(1.0, 13.0) / 10.0
    plant.set_state(x)
    assert np.array_equal(plant.state(), x)
    elbow = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_JOINT, 'elbow_joint')
    assert plant.data.qpos[plant.model.jnt_qposadr[elbow]] == x[2]
    assert plant.data.qvel[plant.model.jnt_dofadr[elbow]] == x[8]


def test_a_step_is_mujocos_own_integration_over_the_substeps(ur5):
    plant = mujoco_plant(ur5)
    assert (plant.substeps, plant.integrator) == (10, 'implicitfast')
    assert plant.timestep * plant.substeps == pytest.approx(ur5.dt)
    x = np.concatenate([ur5.x0[:6], 0.3 * np.ones(6)])
    u = np.array([10.0, -20.0, 5.0, 1.0, -1.0, 0.5])
    got = plant.step(x, u, noisy=False)
    model, data = plant.model, mujoco.MjData(plant.model)
    data.qpos[:], data.qvel[:], data.ctrl[:] = x[:6], x[6:], u
    for _ in range(10):
        mujoco.mj_step(model, data)
    assert np.allclose(got, np.concatenate([data.qpos, data.qvel]), rtol=0, atol=1e-12)
    assert not np.allclose(got, x)
    beyond = plant.step(x, 10.0 * ur5.u_max, noisy=False)
    assert np.allclose(beyond, plant.step(x, ur5.u_max, noisy=False))  # the motors clip


def test_one_euler_step_of_dt_is_the_planners_step_so_the_robot_is_the_same(ur5):
    """Same integrator and step: only a wrong body, joint or motor could differ."""
    plant = mujoco_plant(ur5, timestep=ur5.dt, integrator_name='euler')
    result = one_step_error(ur5, plant, n=200, input_scale=0.05, speed=1.0)
    assert result.p99.max() < 1e-9, result.summary()


def test_the_ur5_one_step_error_against_the_planners_model_is_small(ur5):
    """Measured (10 substeps of implicitfast, 1000 draws, 10 % of the effort range):
    p99 0.031 rad (wrist 3) in positions, 0.142 rad/s (wrist 3) in velocities."""
    result = one_step_error(ur5, mujoco_plant(ur5), input_scale=0.1)
    assert result.p99[:6].max() < 0.05 and result.p99[6:].max() < 0.25, result.summary()
    assert result.median.max() < 0.02
    assert result.median.max() > 1e-4  # substeps differ from one Euler step: not the model


def test_a_locked_joint_is_welded_at_its_position():
    task = tasks.make('ur5_reach', {'locked_joints': {'elbow_joint': 1.2}})
    plant = mujoco_plant(task, timestep=task.dt, integrator_name='euler')
    assert plant.model.nv == 5
    assert one_step_error(task, plant, n=100, input_scale=0.05, speed=1.0).p99.max() < 1e-9


@pytest.mark.parametrize('name', sorted(TOYS))
def test_the_shipped_mjcf_toys_match_the_built_in_dynamics(name):
    """One Euler step of dt: the pendulum's is semi-implicit as MuJoCo's (only the damping
    differs, implicit in MuJoCo); the cart-pole's explicit (positions differ by dt^2 a)."""
    task = tasks.make(name)
    exact = one_step_error(task, mujoco_plant(task, timestep=task.dt, integrator_name='euler'))
    n = task.nx // 2
    assert exact.p99[n:].max() < {'pendulum': 1e-3, 'cartpole': 1e-12}[name], exact.summary()
    assert exact.p99[:n].max() < {'pendulum': 5e-5, 'cartpole': 1e-3}[name], exact.summary()
    default = one_step_error(task, mujoco_plant(task))
    assert default.p99.max() < {'pendulum': 0.05, 'cartpole': 1e-3}[name], default.summary()


def test_the_pendulum_falls_the_way_the_model_does():
    task = tasks.make('pendulum')
    plant = mujoco_plant(task, noise=False)
    x = np.array([0.3, 0.0])
    for _ in range(5):
        x_model = np.asarray(task.dynamics(x[None], np.zeros((1, 1))))[0]
        x = plant.step(x, np.zeros(1))
        assert np.sign(x[1]) == np.sign(x_model[1]) == 1.0


def test_noise_is_a_force_with_the_tasks_velocity_spread():
    task = tasks.make('pendulum', {'process_noise': 1e-2})
    quiet = mujoco_plant(task, noise=False)
    x, u = np.array([np.pi, 0.0]), np.zeros(1)
    base = quiet.step(x, u)
    plant = mujoco_plant(task, seed=3)
    dv = np.array([plant.step(x, u)[1] - base[1] for _ in range(2000)])
    assert np.std(dv) == pytest.approx(0.1, rel=0.1)
    again = mujoco_plant(task, seed=3)
    assert again.step(x, u)[1] - base[1] == pytest.approx(dv[0])


def test_mass_and_damping_scales_change_the_mujoco_model(ur5):
    nominal, heavy = mujoco_plant(ur5), mujoco_plant(ur5, mass_scale=2.0)
    assert np.allclose(heavy.model.body_mass, 2.0 * nominal.model.body_mass)
    x, u = ur5.x0, 0.05 * ur5.u_max

    def push(plant):
        return plant.step(x, u, noisy=False)[6:] - plant.step(x, 0 * u, noisy=False)[6:]

    assert np.allclose(push(heavy), push(nominal) / 2.0, rtol=0.02, atol=1e-6)
    pendulum = tasks.make('pendulum')
    damped = mujoco_plant(pendulum, damping_scale=3.0).model.dof_damping
    assert damped == pytest.approx(3.0 * mujoco_plant(pendulum).model.dof_damping)


def test_the_plant_records_engine_version_step_and_model_hash(ur5):
    info = mujoco_plant(ur5).info()
    assert info['engine'] == 'mujoco' and info['version'] == mujoco.__version__
    assert info['integrator'] == 'implicitfast' and info['substeps'] == 10
    assert len(str(info['model_sha256'])) == 64
    assert mujoco_plant(ur5, mass_scale=2.0).info()['model_sha256'] == info['model_sha256']


def test_unloadable_meshes_are_dropped_with_one_line():
    task = tasks.make('ur5_reach', {'urdf': tasks.make('ur5_reach').arm.robot.urdf.replace(
        'collision/base.stl', 'collision/missing.stl')})
    note = mujoco_plant(task).note
    assert len(note.splitlines()) == 1 and 'dropped 1 collision meshes' in note


@pytest.mark.parametrize(('change', 'message'), [
    ({'timestep': 0.003}, 'does not divide'),
    ({'timestep': -1.0}, 'positive number'),
    ({'integrator_name': 'verlet'}, 'unknown integrator'),
    ({'mass_scale': 0.0}, 'mass_scale must be'),
    ({'mjcf': '/nonexistent/robot.xml'}, 'no MJCF file'),
])
def test_bad_plant_options_are_one_line(ur5, change, message):
    with pytest.raises(PlantError, match=message) as error:
        mujoco_plant(ur5, **change)
    assert len(str(error.value).splitlines()) == 1


def test_bad_states_inputs_and_tasks_are_one_line(ur5, tmp_path):
    plant = mujoco_plant(ur5)
    for call in (lambda: plant.step(np.zeros(3), np.zeros(6)),
                 lambda: plant.step(np.zeros(12), np.full(6, np.nan)),
                 lambda: mujoco_plant(tasks.make('linear_covariance')),
                 lambda: one_step_error(ur5, plant, n=0)):
        with pytest.raises(PlantError) as error:
            call()
        assert len(str(error.value).splitlines()) == 1
    bad = tmp_path / 'bad.xml'
    bad.write_text('<mujoco><worldbody><body><joint name="x"/><geom size="0.1"/></body>'
                   '</worldbody></mujoco>')
    with pytest.raises(PlantError, match='no joint') as error:
        mujoco_plant(tasks.make('pendulum'), mjcf=bad)
    assert len(str(error.value).splitlines()) == 1


def test_substeps_reach_dt():
    assert substeps(0.02, None) == (pytest.approx(0.002), 10)
    assert substeps(0.03, None) == (pytest.approx(0.002), 15)
    assert substeps(0.05, 0.05) == (0.05, 1)
    step, count = substeps(0.005, None)
    assert count == 3 and step * count == pytest.approx(0.005)


def test_without_mujoco_the_plant_is_one_line(monkeypatch, ur5):
    import sys

    monkeypatch.setitem(sys.modules, 'mujoco', None)
    with pytest.raises(PlantError, match=r'pip install mujoco==4\.0\.0') as error:
        mujoco_plant(ur5)
    assert len(str(error.value).splitlines()) == 1


def test_compare_plant_prints_json_per_state_dimension(capsys):
    import json

    from i2c_ros import cli

    assert cli.main(['compare-plant', 'cartpole', '--samples', '50', '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out['p99']) == {'x', 'theta', 'x_dot', 'theta_dot'} and out['samples'] == 50
    assert max(out['p99'].values()) < 1e-3 and out['plant']['engine'] == 'mujoco'
    assert cli.main(['compare-plant', 'cartpole', '--integrator', 'verlet']) == 2
    assert capsys.readouterr().err.count('\n') == 1
