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


def test_shipped_configs_are_valid_for_the_parameter_table():
    for task in ('pendulum', 'cartpole'):
        cfg = yaml.safe_load((ROOT / 'config' / f'{task}.yaml').read_text())
        planner = cfg['planner_node']['ros__parameters']
        assert planner['task'] == task
        for name, value in planner.items():
            spec = parameters.BY_NAME[name]
            assert spec.check(value) is None, (task, name, value)
        assert cfg['simulator_node']['ros__parameters']['task'] == task


def test_launch_file_starts_both_nodes_with_the_task_config():
    source = (ROOT / 'launch' / 'demo.launch.py').read_text()
    tree = ast.parse(source)
    names = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    assert 'generate_launch_description' in names
    assert "executable='planner_node'" in source and "executable='simulator_node'" in source
    assert "'config', f'{task}.yaml'" in source
