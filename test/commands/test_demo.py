"""``i2c-ros demo`` before any node starts, and its summary's lines."""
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


def test_the_summary_states_the_parameter_file_or_the_defaults():
    text = demo.format_summary({'task': 'urdf', 'config': None, 'config_defaults': {
        'text': 'inference linearize, replan 20 Hz', 'planner_node': {'horizon': 50}}})
    assert '      parameter file: n/a\n            defaults: inference linearize, replan 20 Hz' \
        in text
    shipped = demo.format_summary({'task': 'ur5_reach', 'config': '/x/ur5_reach.yaml'})
    assert 'parameter file: /x/ur5_reach.yaml' in shipped and 'defaults' not in shipped
