"""The recorded plant: the engine a bag says it ran on, builtin when it says nothing."""
import json

from i2c_ros.analysis.recorded import plant_info
from i2c_ros.commands.analyze import plant_text
from i2c_ros.wire import names

MUJOCO = {'engine': 'mujoco', 'version': '4.0.0', 'timestep': 0.002, 'substeps': 25,
          'integrator': 'implicitfast', 'model_sha256': 'ab' * 32}


def _metadata(plant: object) -> dict[str, dict[str, str]]:
    record = {'task': json.dumps('pendulum')}
    if plant is not None:
        record[names.PLANT] = json.dumps(plant)
    return {names.SIMULATOR_PARAMETERS: record}


def test_a_bag_without_a_plant_ran_the_builtin_engine():
    assert plant_info({}) == {'engine': 'builtin'}
    assert plant_info(_metadata(None)) == {'engine': 'builtin'}
    assert plant_info(_metadata('garbled')) == {'engine': 'builtin'}


def test_the_recorded_mujoco_plant_is_read_back_and_shown():
    assert plant_info(_metadata(MUJOCO)) == MUJOCO
    line = plant_text(MUJOCO)
    assert line.startswith('mujoco 4.0.0, 25 x 0.002 s steps, implicitfast, model sha256 abab')
    assert plant_text({'engine': 'builtin'}).startswith('builtin')
