"""What ``i2c-ros demo`` starts the nodes with: a parameter file, or defaults for a URDF task."""
import pytest

from i2c_ros import tasks
from i2c_ros.commands import CommandError, demo_config
from i2c_ros.ros import bringup
from i2c_ros.ros.share import config_path
from i2c_ros.wire import names

UR5 = bringup.read_parameters(config_path('ur5_reach'))


class Timer:
    """A stand-in for :func:`demo_config.replan_ms`: a fixed figure, and what it was asked."""

    def __init__(self, ms: float) -> None:
        self.ms, self.calls = ms, []

    def __call__(self, task, planner):
        self.calls.append((task.name, task.dt, dict(planner)))
        return self.ms


@pytest.fixture(scope='module')
def ur5_urdf():
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    return tasks.make('urdf', {'robot': 'ur5', 'frame': 'tool0', 'dt': 0.02,
                               'compiled': False})


def test_a_urdf_task_without_a_config_gets_the_urdf_defaults(ur5_urdf):
    timer = Timer(6.0)
    setup = demo_config.choose_setup('urdf', ur5_urdf, None, '{robot: ur5, dt: 0.02}', timer)
    planner, simulator = setup.defaults[names.PLANNER_NODE], setup.defaults[names.SIMULATOR_NODE]
    assert setup.config is None and len(timer.calls) == 1
    name, dt, measured = timer.calls[0]
    assert (name, dt) == ('urdf:ur5', 0.02) and measured['horizon'] == 50  # 1 s at dt 0.02
    assert measured['inference'] == 'linearize'  # timed as the planner will replan
    assert planner['inference'] == 'linearize' and planner['horizon'] == 50
    assert planner['replan_rate'] == 20.0  # 6 ms fit half of 50 ms: the UR5's rate
    for name in ('replan_trigger', 'iterations_per_replan', 'warmup_iterations'):
        assert planner[name] == UR5[names.PLANNER_NODE][name]
    assert names.TASK not in planner and names.TASK not in simulator
    assert simulator == {k: v for k, v in UR5[names.SIMULATOR_NODE].items()
                         if k not in (names.TASK, 'wait_for_planner')}
    assert 'planner_node:inference:="linearize"' in setup.params()
    assert 'planner_node:replan_rate:=20.0' in setup.params()
    note = setup.note('urdf')
    assert '\n' not in note
    assert note.startswith("demo: no config for 'urdf'; URDF defaults: inference linearize, "
                           'replan 20 Hz (a warm replan of 3 EM iterations measured at 6 ms), '
                           'horizon 50')
    record = setup.record()
    assert record['config'] is None and record['config_defaults']['replan_ms'] == 6.0
    assert record['config_defaults']['planner_node'] == planner
    assert record['config_defaults']['from'] == str(config_path('ur5_reach'))


def test_a_slow_model_gets_a_replan_rate_it_sustains(ur5_urdf):
    setup = demo_config.choose_setup('urdf', ur5_urdf, None, '', Timer(120.0))
    assert setup.defaults[names.PLANNER_NODE]['replan_rate'] == 4.0  # 120 ms < half of 250 ms
    assert 'replan 4 Hz (a warm replan of 3 EM iterations measured at 1.2e+02 ms)' \
        in setup.note('urdf')


def test_the_horizon_of_the_task_args_is_kept(ur5_urdf):
    timer = Timer(1.0)
    task = ur5_urdf.with_options(horizon=80, dt=0.01)
    setup = demo_config.choose_setup('urdf', task, None, '{robot: ur5, horizon: 80}', timer)
    assert 'horizon' not in setup.defaults[names.PLANNER_NODE]
    assert 'horizon' not in timer.calls[0][2]  # the task's own, 80
    assert 'horizon 80,' in setup.note('urdf')
    other = demo_config.choose_setup('urdf', task, None, '{robot: ur5}', timer)
    assert other.defaults[names.PLANNER_NODE]['horizon'] == 100  # 1 s at dt 0.01


def test_a_config_or_a_shipped_one_comes_first(ur5_urdf, tmp_path):
    timer = Timer(1.0)
    mine = tmp_path / 'mine.yaml'
    chosen = demo_config.choose_setup('urdf', ur5_urdf, str(mine), '', timer)
    assert chosen == demo_config.Setup(mine)
    shipped = demo_config.choose_setup('ur5_reach', ur5_urdf, None, '', timer)
    assert shipped == demo_config.Setup(config_path('ur5_reach')) and shipped.params() == []
    assert shipped.record() == {'config': str(config_path('ur5_reach'))}
    assert timer.calls == []


def test_a_builtin_task_without_a_config_is_refused_in_one_line():
    with pytest.raises(CommandError) as info:
        demo_config.choose_setup('linear_covariance', tasks.make('linear_covariance'), None, '',
                          Timer(1.0))
    assert str(info.value) == ("no shipped config for task 'linear_covariance', which is not a "
                               'URDF task; pass --config with a parameter file of '
                               'planner_node and simulator_node')


def test_a_plugin_task_without_a_config_runs_on_the_node_defaults():
    setup = demo_config.choose_setup('my_robot:make', tasks.make('pendulum'), None, '', Timer(1.0))
    assert setup == demo_config.Setup(None) and setup.params() == []


@pytest.mark.parametrize(('ms', 'rate'), [
    (0.5, 20.0), (25.0, 20.0), (26.0, 19.0), (30.0, 16.0), (120.0, 4.0), (900.0, 1.0),
    (0.0, 20.0)])
def test_the_sustainable_rate_leaves_half_the_period_to_the_rest(ms, rate):
    assert demo_config.sustainable_rate(ms, 20.0) == rate


def test_the_measurement_times_warm_replans_of_the_task(ur5_urdf):
    ms = demo_config.replan_ms(ur5_urdf, {'horizon': 10, 'inference': 'linearize',
                                   'iterations_per_replan': 2, 'replan_rate': 20.0})
    assert 0.0 < ms < 1e3
