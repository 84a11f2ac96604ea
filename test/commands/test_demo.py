"""``i2c-ros demo`` before any node starts, and its summary's lines."""
import sys

from i2c_ros.commands import demo, dispatch


def test_the_demo_refuses_a_task_without_a_config_before_starting_a_node(tmp_path, capsys):
    bag = tmp_path / 'x.mcap'
    code = dispatch.main(['demo', '--task', 'linear_covariance', '--duration', '1',
                          '--bag', str(bag)])
    err = capsys.readouterr().err
    assert code == 2 and err.count('\n') == 1 and 'Traceback' not in err
    assert err.startswith("i2c-ros demo: error: no shipped config for task "
                          "'linear_covariance'") and 'pass --config' in err
    assert not bag.exists()


def test_the_demo_on_mujoco_without_mujoco_is_one_line_before_a_node_starts(tmp_path, capsys,
                                                                             monkeypatch):
    monkeypatch.setitem(sys.modules, 'mujoco', None)  # import mujoco raises ImportError
    bag = tmp_path / 'x.mcap'
    code = dispatch.main(['demo', '--engine', 'mujoco', '--duration', '1', '--bag', str(bag)])
    err = capsys.readouterr().err
    assert code == 2 and err.count('\n') == 1 and 'Traceback' not in err
    assert err.startswith('i2c-ros demo: error: the MuJoCo plant needs MuJoCo (pip install')
    assert not bag.exists()


def test_the_demo_passes_the_engine_to_the_simulator(monkeypatch, tmp_path):
    seen: list[list[str]] = []
    monkeypatch.setattr(demo, 'run_closed_loop',
                        lambda task, duration, bag, domain, params, *rest: seen.append(params)
                        or {})
    monkeypatch.setattr(demo, 'analyse', lambda *a: None)
    monkeypatch.setattr(demo, 'summarise', lambda *a: {})
    args = dispatch.build_parser().parse_args(['demo', '--engine', 'mujoco', '--no-report',
                                               '--domain-id', '201'])
    setup = demo.choose_setup('pendulum', None, None, '')
    demo._run_once(args, tmp_path / 'x.mcap', setup)
    assert 'simulator_node:engine:=mujoco' in seen[0]


def test_the_summary_states_the_parameter_file_or_the_defaults():
    text = demo.format_summary({'task': 'urdf', 'config': None, 'config_defaults': {
        'text': 'inference linearize, replan 20 Hz', 'planner_node': {'horizon': 50}}})
    assert '      parameter file: n/a\n            defaults: inference linearize, replan 20 Hz' \
        in text
    shipped = demo.format_summary({'task': 'ur5_reach', 'config': '/x/ur5_reach.yaml'})
    assert 'parameter file: /x/ur5_reach.yaml' in shipped and 'defaults' not in shipped


def _summary_of(task, analysed: dict) -> dict:
    from pathlib import Path

    from i2c_ros.analysis.result import Analysis, Series

    analysis = Analysis(summary=analysed, series=Series(), task=task)
    return demo.summarise(task.name, 1.0, Path('run.mcap'), analysis)


def test_the_summary_has_the_joint_limit_figures_of_a_task_with_position_limits():
    from i2c_ros import tasks

    inf = float('inf')
    limited = tasks.cartpole().with_options(position_limits=((-0.5, 0.5), (-inf, inf)))
    analysed = {'joint_limit_violations': 4, 'joint_limit_violations_by_joint': {'cart': 4},
                'planned_violation_max': 0.03125}
    result = _summary_of(limited, analysed)
    assert result['joint_limit_violations'] == 4 and result['planned_violation_max'] == 0.03125
    text = demo.format_summary(result)
    assert 'states past a limit: 4\n' in text and 'planned violation max: 0.0312\n' in text
    none = {'joint_limit_violations': None, 'planned_violation_max': None}
    plain = _summary_of(tasks.cartpole(), none)
    assert 'joint_limit_violations' not in plain and 'planned_violation_max' not in plain
    assert 'states past a limit' not in demo.format_summary(plain)


def test_the_executor_figures_come_from_its_status_and_name_the_control_source():
    from i2c_ros.commands.demo_runs import executor_figures
    from i2c_ros.wire import names

    assert executor_figures({'executor_status': None}) == {}
    status = {names.COMMAND_LATENCY_MS_P50: '0.41', names.COMMAND_LATENCY_MS_P99: '0.93',
              'commands': '198', 'zero_commands': '2', 'start_commands': '0',
              'rejected_states': 'x'}
    figures = executor_figures({'executor_status': status})
    assert figures == {'control_source': 'executor', names.EXECUTOR_LATENCY_MS_P50: 0.41,
                       names.EXECUTOR_LATENCY_MS_P99: 0.93, 'executor_commands': 198,
                       'executor_zero_commands': 2, 'executor_start_commands': 0,
                       'executor_rejected_states': 0}
    text = demo.format_summary(figures)
    assert 'executor latency p99: 0.93 ms' in text and 'executor commands: 198' in text


def test_the_demo_writes_the_animation_beside_the_bag_and_shows_it_in_the_report(tmp_path,
                                                                                capsys):
    import numpy as np

    from i2c_ros import tasks
    from i2c_ros.analysis.result import Analysis, Series

    t = np.arange(40) * 0.05
    states = np.stack([np.linspace(np.pi, 0.0, 40), np.zeros(40)], axis=1)
    bag = tmp_path / 'pendulum-1.mcap'
    swing = Analysis(summary={'bag': str(bag)}, task=tasks.make('pendulum'),
                     series=Series(state_t=t, states=states, state_t_plant=t))
    out = demo.write_outputs(swing, bag)
    assert out['animation'] == str(tmp_path / 'pendulum-1.gif')
    assert (tmp_path / 'pendulum-1.gif').read_bytes()[:6] == b'GIF89a'
    assert 'id="animation"' in (tmp_path / 'pendulum-1.html').read_text()
    still = Analysis(summary={'bag': str(bag)}, task=tasks.make('pendulum'),
                     series=Series(state_t=t[:1], states=states[:1], state_t_plant=t[:1]))
    (tmp_path / 'pendulum-1.gif').unlink()
    assert 'animation' not in demo.write_outputs(still, bag)
    assert not (tmp_path / 'pendulum-1.gif').exists()
    assert capsys.readouterr().err == ('i2c-ros demo: no animation: too few finite recorded '
                                       'states (1; an animation needs 2)\n')
