"""The ament_python package files agree with each other and with the shipped configs."""
import ast
import pathlib
import xml.etree.ElementTree as ET

import yaml

from i2c_ros.ros import parameters

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_package_xml_declares_the_runtime_dependencies():
    root = ET.parse(ROOT / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == 'i2c_ros'
    deps = {e.text for e in root.findall('exec_depend')}
    assert {'rclpy', 'std_msgs', 'sensor_msgs', 'trajectory_msgs', 'diagnostic_msgs',
            'python3-numpy', 'python3-scipy'} <= deps
    assert root.find('export/build_type').text == 'ament_python'
    assert (ROOT / 'resource' / 'i2c_ros').exists()


def test_setup_cfg_installs_scripts_where_ros2_run_looks():
    text = (ROOT / 'setup.cfg').read_text()
    assert 'script_dir=$base/lib/i2c_ros' in text
    assert 'install_scripts=$base/lib/i2c_ros' in text


def test_shipped_configs_are_valid_for_the_parameter_tables():
    """Every shipped config names only declared parameters with good values, and its
    simulator waits for the planner (so a hand-started run loses no state)."""
    from i2c_ros.ros import simulator_parameters

    configs = sorted((ROOT / 'config').glob('*.yaml'))
    assert len(configs) >= 4
    for path in configs:
        cfg = yaml.safe_load(path.read_text())
        planner = cfg['planner_node']['ros__parameters']
        simulator = cfg['simulator_node']['ros__parameters']
        assert planner['task'] == simulator['task'] == path.stem
        for table, values in ((parameters.BY_NAME, planner),
                              (simulator_parameters.BY_NAME, simulator)):
            for name, value in values.items():
                if name not in simulator_parameters.ARRAYS:
                    assert table[name].check(value) is None, (path.name, name, value)
        assert simulator.get('wait_for_planner') is True, path.name


def test_launch_file_starts_both_nodes_with_the_task_config():
    source = (ROOT / 'launch' / 'demo.launch.py').read_text()
    tree = ast.parse(source)
    names = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    assert 'generate_launch_description' in names
    assert "executable='planner_node'" in source and "executable='simulator_node'" in source
    assert "'config', f'{task}.yaml'" in source
