"""The package builds as an ament_python package with colcon and its nodes start from install/.

colcon and its extensions come from the venv (colcon-core, colcon-ros,
colcon-python-setup-py); ``--packages-select`` needs colcon-package-selection and is used
when installed, else the workspace's only package is selected by ``--base-paths``.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.ros]

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
PACKAGE_PARTS = ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'i2c_ros', 'config',
                 'launch')


def _colcon_env(tmp: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(('AMENT_', 'COLCON_', 'CMAKE_PREFIX', 'PYTHONPATH'))}
    env['PATH'] = f'{VENV_BIN}{os.pathsep}{env.get("PATH", "/usr/bin:/bin")}'
    env['COLCON_HOME'] = str(tmp / 'colcon_home')
    return env


def test_colcon_build_and_run(tmp_path: Path, lock_domain) -> None:
    colcon = VENV_BIN / 'colcon'
    if not colcon.exists():
        pytest.fail(f'{colcon} missing: install requirements/test.txt (scripts/setup-venv.sh '
                    '--test)')
    ws = tmp_path / 'ws'
    src = ws / 'src' / 'i2c_ros'
    src.mkdir(parents=True)
    ignore = shutil.ignore_patterns('__pycache__', '*.pyc', '*.egg-info')
    for part in PACKAGE_PARTS:
        origin = REPO / part
        if origin.is_dir():
            shutil.copytree(origin, src / part, ignore=ignore)
        elif origin.exists():
            shutil.copy2(origin, src / part)
    env = _colcon_env(tmp_path)
    help_text = subprocess.run([str(colcon), 'build', '--help'], capture_output=True, text=True,
                               env=env, cwd=ws).stdout
    select = (['--packages-select', 'i2c_ros'] if '--packages-select' in help_text
              else ['--base-paths', str(ws / 'src')])
    start = time.monotonic()
    build = subprocess.run([str(colcon), '--log-base', str(ws / 'log'), 'build', *select,
                            '--event-handlers', 'console_direct-'],
                           capture_output=True, text=True, env=env, cwd=ws, timeout=300)
    assert build.returncode == 0, build.stdout[-4000:] + build.stderr[-4000:]
    assert time.monotonic() - start < 120

    install = ws / 'install' / 'i2c_ros'
    scripts = install / 'lib' / 'i2c_ros'
    for name in ('planner_node', 'simulator_node', 'executor_node'):
        assert (scripts / name).is_file(), sorted(p.name for p in scripts.glob('*'))
        assert os.access(scripts / name, os.X_OK)
    assert (install / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'i2c_ros'
            ).is_file()
    assert (install / 'share' / 'i2c_ros' / 'package.xml').is_file()
    site = next(install.glob('lib/python3*/site-packages'))
    assert (site / 'i2c_ros' / 'ros' / 'simulator_node.py').is_file()

    run_env = {**_colcon_env(tmp_path), 'PYTHONPATH': str(site), 'PYTHONUNBUFFERED': '1',
               'AMENT_PREFIX_PATH': str(install), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    where = subprocess.run([sys.executable, '-c', 'import i2c_ros; print(i2c_ros.__file__)'],
                           capture_output=True, text=True, env=run_env, cwd=tmp_path)
    assert Path(where.stdout.strip()).is_relative_to(site), where.stdout + where.stderr
    if (site / 'i2c_ros' / 'ros' / 'planner_node.py').is_file():
        planner = subprocess.run([sys.executable, '-c', 'import i2c_ros.ros.planner_node'],
                                 capture_output=True, text=True, env=run_env, cwd=tmp_path)
        assert planner.returncode == 0, planner.stderr[-3000:]

    domain = lock_domain()
    bag = tmp_path / 'installed.mcap'
    log = tmp_path / 'simulator.log'
    with open(log, 'wb') as out:
        proc = subprocess.Popen(
            [sys.executable, str(scripts / 'simulator_node'), '--ros-args',
             '-p', 'task:=pendulum', '-p', f'bag_path:={bag}'],
            env={**run_env, 'ROS_DOMAIN_ID': str(domain)}, cwd=tmp_path, stdout=out,
            stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 120.0  # a fresh install compiles the task's model once
        while 'simulating pendulum' not in log.read_text(errors='replace') \
                and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(2.0)
        assert proc.poll() is None, log.read_text()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=15) == 0, log.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = log.read_text()
    assert 'simulating pendulum' in text and str(site) in _module_path(run_env, tmp_path)
    from mcap.reader import make_reader

    with open(bag, 'rb') as f:
        stats = make_reader(f).get_summary().statistics
    assert stats.message_count > 0  # it stepped and published state


def _module_path(env: dict[str, str], cwd: Path) -> str:
    """Where the installed simulator module is imported from under ``env``."""
    out = subprocess.run([sys.executable, '-c',
                          'import i2c_ros.ros.simulator_node as m; print(m.__file__)'],
                         capture_output=True, text=True, env=env, cwd=cwd)
    return out.stdout
