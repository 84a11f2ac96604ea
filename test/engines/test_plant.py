"""The plant choice: the built-in plant, the MuJoCo plant behind the same protocol, errors."""
import sys

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.engines.mujoco_import import PlantError
from i2c_ros.engines.plant import BuiltinPlant, engine_line, make_plant, noise_factor


@pytest.fixture(scope='module')
def pendulum():
    return tasks.make('pendulum')


def test_the_builtin_step_is_the_tasks_dynamics_plus_the_seeded_jump(pendulum):
    cov = np.diag([1e-4, 4e-4])
    plant = make_plant(pendulum, seed=3)
    plant.set_process_noise(cov)
    x, u = np.array([0.3, -0.2]), np.array([0.5])
    got = plant.step(x, u)
    mean = pendulum.dynamics(x[None, :], u[None, :])[0]
    jump = np.diag(np.sqrt([1e-4, 4e-4])) @ np.random.default_rng(3).standard_normal(2)
    assert np.allclose(got, mean + jump, rtol=0, atol=1e-12)
    assert np.array_equal(plant.step(x, u, noisy=False), mean)


def test_a_zero_noise_builtin_plant_is_deterministic(pendulum):
    plant = make_plant(pendulum)
    plant.set_process_noise(np.zeros((2, 2)))
    x, u = np.array([0.3, -0.2]), np.array([0.5])
    assert np.array_equal(plant.step(x, u), pendulum.dynamics(x[None, :], u[None, :])[0])


def test_noise_factor_reproduces_isotropic_and_singular_covariances():
    assert noise_factor(np.zeros((3, 3))) is None
    assert np.array_equal(noise_factor(4.0 * np.eye(2)), 2.0 * np.eye(2))
    singular = np.array([[1.0, 1.0], [1.0, 1.0]])
    factor = noise_factor(singular)
    assert factor is not None and np.allclose(factor @ factor.T, singular)


def test_the_builtin_info_says_builtin_one_task_step(pendulum):
    info = BuiltinPlant(pendulum).info()
    assert info['engine'] == 'builtin' and info['substeps'] == 1
    assert info['timestep'] == pendulum.dt
    assert engine_line(BuiltinPlant(pendulum)) == 'builtin'


def test_unknown_engines_and_builtin_scales_are_one_line(pendulum):
    with pytest.raises(PlantError, match="unknown engine 'bullet'"):
        make_plant(pendulum, 'bullet')
    with pytest.raises(PlantError, match='task arguments'):
        make_plant(pendulum, mass_scale=1.2)


def test_mujoco_not_installed_is_one_plant_error(pendulum, monkeypatch):
    monkeypatch.setitem(sys.modules, 'mujoco', None)
    with pytest.raises(PlantError, match='needs MuJoCo') as error:
        make_plant(pendulum, 'mujoco')
    assert '\n' not in str(error.value)


def test_the_mujoco_plant_steps_as_mj_step_does_and_records_itself(pendulum):
    mj = pytest.importorskip('mujoco')
    plant = make_plant(pendulum, 'mujoco', seed=1, timestep=0.01, integrator_name='rk4')
    info = plant.info()
    assert info['engine'] == 'mujoco' and info['version'] == mj.__version__
    assert (info['substeps'], info['integrator']) == (round(pendulum.dt / 0.01), 'rk4')
    assert len(str(info['model_sha256'])) == 64
    assert engine_line(plant).startswith(f'mujoco {mj.__version__} (')
    x, u = np.array([0.3, -0.2]), np.array([0.5])
    model = plant.model  # type: ignore[attr-defined]
    data = mj.MjData(model)
    data.qpos[:], data.qvel[:], data.ctrl[:] = x[:1], x[1:], u
    mj.mj_step(model, data, nstep=info['substeps'])
    assert np.allclose(plant.step(x, u, noisy=False), [data.qpos[0], data.qvel[0]],
                       rtol=0, atol=1e-12)


def test_the_mujoco_noise_follows_set_process_noise(pendulum):
    pytest.importorskip('mujoco')
    plant = make_plant(pendulum, 'mujoco', seed=1)
    x, u = np.array([0.3, -0.2]), np.array([0.5])
    quiet = plant.step(x, u, noisy=False)
    plant.set_process_noise(np.zeros((2, 2)))
    assert np.array_equal(plant.step(x, u), quiet)
    plant.set_process_noise(1e-2 * np.eye(2))
    assert not np.allclose(plant.step(x, u), quiet)


def test_the_mujoco_mismatch_scales_its_model(pendulum):
    pytest.importorskip('mujoco')
    nominal = make_plant(pendulum, 'mujoco')
    heavy = make_plant(pendulum, 'mujoco', mass_scale=2.0, damping_scale=3.0)
    assert np.allclose(heavy.model.body_mass, 2.0 * nominal.model.body_mass)  # type: ignore
    assert np.allclose(heavy.model.dof_damping, 3.0 * nominal.model.dof_damping)  # type: ignore
    assert heavy.info()['model_sha256'] == nominal.info()['model_sha256']  # the same file


def test_a_timestep_that_does_not_divide_dt_is_one_line(pendulum):
    pytest.importorskip('mujoco')
    with pytest.raises(PlantError, match='does not divide'):
        make_plant(pendulum, 'mujoco', timestep=0.003)
