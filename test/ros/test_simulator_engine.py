"""simulator_node on MuJoCo (``engine: mujoco``): the closed loop, the plant, bad inputs.

The closed loop runs planner_node and simulator_node as processes on the test's domain;
the bags are read back with the ``mcap`` library.
"""
from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest
from interface_helpers import PENDULUM_CONFIG, start_planner, start_simulator, wait_log
from sensor_msgs.msg import JointState

from i2c_ros import tasks
from i2c_ros.commands.demo import summarise
from i2c_ros.engines.plant import make_plant
from i2c_ros.wire import names

mujoco = pytest.importorskip('mujoco', reason='engine mujoco needs pip install mujoco==4.0.0')
pytestmark = [pytest.mark.ros, pytest.mark.slow]
TORQUE = 0.7
"""The constant command of the plant test (N m, within the pendulum's limits)."""


def _plant_record(metadata: dict[str, dict[str, str]]) -> dict[str, object]:
    return json.loads(metadata[names.SIMULATOR_PARAMETERS][names.PLANT])


def test_the_pendulum_swings_up_on_mujoco_and_the_bag_says_so(ros, processes, tmp_path,
                                                               mcap_prefix):
    bag = tmp_path / 'mujoco.mcap'
    planner = start_planner(processes, params_file=PENDULUM_CONFIG)
    sim = start_simulator(processes, f'bag_path:={bag}', 'engine:=mujoco',
                          params_file=PENDULUM_CONFIG)
    wait_log(ros, processes, sim, 'planner matched; stepping')
    assert f'on mujoco {mujoco.__version__} (' in processes.log(sim)
    ros.spin_for(9.0)
    assert processes.stop(sim) == 0 and processes.stop(planner) == 0
    result = summarise('pendulum', 9.0, bag)
    assert result['upright'] is True and result['time_to_upright_s'] <= 6.0, result
    assert result['engine'] == 'mujoco'
    _, metadata, complete = mcap_prefix(bag)
    plant = _plant_record(metadata)
    assert complete and plant['engine'] == 'mujoco' and plant['version'] == mujoco.__version__
    assert plant['integrator'] == 'implicitfast' and len(str(plant['model_sha256'])) == 64


def _wrapped(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``|a - b|`` with the angle (entry 0) compared modulo a turn."""
    d = np.abs(a - b)
    d[0] = abs((a[0] - b[0] + math.pi) % (2 * math.pi) - math.pi)
    return d


def _steps_between(plant, x: np.ndarray, y: np.ndarray, u: np.ndarray) -> int | None:
    """How many noise-free plant steps take ``x`` to ``y`` exactly (1 to 5), or None."""
    for k in range(1, 6):
        x = plant.step(x, u, noisy=False)
        if _wrapped(x, y).max() < 1e-9:
            return k
    return None


def test_a_held_torque_moves_the_joint_as_mj_step_does(ros, processes, tmp_path, mcap_prefix):
    bag = tmp_path / 'command.mcap'
    sim = start_simulator(processes, 'task:=pendulum', 'engine:=mujoco', 'process_noise:=0.0',
                          'command_timeout:=0.0', 'wait_for_planner:=false',
                          f'bag_path:={bag}')
    wait_log(ros, processes, sim, 'recording to')
    command = ros.node.create_publisher(JointState, names.COMMAND_TOPIC, 10)
    assert ros.spin_until(lambda: command.get_subscription_count() > 0, 30.0)
    msg = JointState(name=['pendulum'], effort=[TORQUE])
    for _ in range(20):
        command.publish(msg)
        ros.spin_for(0.1)
    ros.spin_for(2.0)
    assert processes.stop(sim) == 0
    messages, _, complete = mcap_prefix(bag)
    states = [np.array([m.position[0], m.velocity[0]]) for topic, _, m in messages
              if topic == '/' + names.STATE_TOPIC]
    assert complete and len(states) > 30
    task = tasks.make('pendulum')
    mujoco_plant, builtin = make_plant(task, 'mujoco'), make_plant(task)
    u = np.array([TORQUE])
    pairs = [(x, y) for x, y in zip(states, states[1:]) if np.abs(y - x).max() > 0]
    counts = [_steps_between(mujoco_plant, x, y, u) for x, y in pairs]
    first = next((i for i, k in enumerate(counts) if k is not None), len(counts))
    driven, counts = pairs[first:], counts[first:]  # from the first step under the command
    assert len(driven) >= 20 and all(k is not None for k in counts), counts
    assert counts.count(1) >= 0.8 * len(counts), counts  # catch-up steps aside
    assert all(_steps_between(builtin, x, y, u) is None for x, y in driven[:10])
    assert all(_steps_between(mujoco_plant, x, y, 0 * u) is None for x, y in driven[:10])


BAD = [
    (['-p', 'mujoco_integrator:=verlet'], 'mujoco_integrator must be one of implicitfast'),
    (['-p', 'mujoco_timestep:=0.003'], 'timestep 0.003 s does not divide the task step'),
    (['-p', 'task:=linear_covariance'], "task 'linear_covariance' has no MuJoCo model"),
]


@pytest.mark.startup
@pytest.mark.parametrize(('args', 'reason'), BAD, ids=[a[1] for a, _ in BAD])
def test_a_bad_mujoco_model_input_is_one_fatal_line(processes, args, reason):
    proc = processes.start([sys.executable, '-m', 'i2c_ros.ros.simulator_node', '--ros-args',
                            '-p', "bag_path:=''", '-p', 'engine:=mujoco', *args], 'simulator')
    assert proc.wait(timeout=60) == 1
    log = processes.log(proc)
    lines = [ln for ln in log.splitlines() if ln.strip() and '[INFO]' not in ln]
    assert reason in log and 'Traceback' not in log, log
    assert len(lines) == 1 and '[FATAL]' in lines[0], log
