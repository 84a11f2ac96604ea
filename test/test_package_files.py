"""The ament_python package files agree with each other, with the license and with the
shipped and example parameter files."""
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

    configs = sorted(p for p in (ROOT / 'config').glob('*.yaml')
                     if not p.stem.endswith('_goals'))  # goal sequences, not parameters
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


def _setup_keywords() -> dict[str, object]:
    """The literal keyword arguments of the ``setup(...)`` call in setup.py."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call)
                and getattr(n.func, 'id', None) == 'setup')
    return {k.arg: k.value.value for k in call.keywords if isinstance(k.value, ast.Constant)}


def test_package_xml_and_setup_py_name_the_same_maintainer_and_license():
    root = ET.parse(ROOT / 'package.xml').getroot()
    maintainer = root.find('maintainer')
    setup = _setup_keywords()
    assert (maintainer.text, maintainer.get('email')) == \
        (setup['maintainer'], setup['maintainer_email'])
    license_ = root.find('license')
    assert license_.text == setup['license'] == 'MIT'
    assert (ROOT / license_.get('file')).is_file()


def test_the_license_file_is_the_mit_text_of_the_package():
    text = (ROOT / 'LICENSE').read_text()
    assert text.startswith('MIT License\n')
    assert 'Copyright (c) ' in text and 'i2c_ros developers' in text.splitlines()[2]
    assert 'Permission is hereby granted, free of charge' in text
    assert 'THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND' in text


def test_example_parameter_files_set_only_parameters_that_do_something():
    """The examples name declared parameters with good values, and none that the nodes
    keep only so that older files load (rclpy would ignore an undeclared one silently)."""
    from i2c_ros.ros import simulator_parameters

    examples = sorted((ROOT / 'examples').glob('*.yaml'))
    assert examples
    for path in examples:
        cfg = yaml.safe_load(path.read_text())
        for node, table in (('planner_node', parameters.BY_NAME),
                            ('simulator_node', simulator_parameters.BY_NAME)):
            for name, value in cfg.get(node, {}).get('ros__parameters', {}).items():
                assert name in table, (path.name, node, name)
                assert 'no effect' not in table[name].description, (path.name, node, name)
                if name not in simulator_parameters.ARRAYS:
                    assert table[name].check(value) is None, (path.name, name, value)
