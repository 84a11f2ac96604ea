"""The bag tools in a Python where ROS cannot be imported: analyse, plot, report, write.

Each check runs in a fresh interpreter whose import system refuses rclpy, every ROS
message and interface package, rosidl, rmw and rcl, and PyYAML (which comes with the ROS
requirements, not with the base ones): a ``sys.meta_path`` finder raises
``ModuleNotFoundError`` for them as if they were not installed. The interpreter reports
what it refused and what it loaded, so the test also sees that the block held.
"""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from bagdata import PARAMETERS, Run

from i2c_ros.analysis.analyze import analyze_bag
from i2c_ros.analysis.plots import FIGURES

ROOT = Path(__file__).resolve().parents[2]

BLOCKER = r'''
import atexit, importlib.abc, json, os, sys

def blocked(name):
    top = name.partition('.')[0]
    return (top in ('rclpy', 'rcl', 'builtin_interfaces', 'yaml', 'launch', 'launch_ros')
            or top.startswith(('rosidl', 'rmw', 'rcl_', 'rpyutils', 'ament'))
            or top.endswith(('_msgs', '_interfaces', '_srvs')))

class RosBlocker(importlib.abc.MetaPathFinder):
    refused = []

    def find_spec(self, name, path=None, target=None):
        if blocked(name):
            RosBlocker.refused.append(name)
            raise ModuleNotFoundError(f'No module named {name!r} (blocked by the test)',
                                      name=name)
        return None

sys.meta_path.insert(0, RosBlocker())

def report():
    try:
        import rclpy  # noqa: F401
        rclpy_importable = True
    except ModuleNotFoundError:
        rclpy_importable = False
    loaded = sorted(m for m in sys.modules if blocked(m))
    i2c = sorted(m for m in sys.modules if m.startswith('i2c_ros'))
    with open(os.environ['BLOCK_REPORT'], 'w') as f:
        json.dump({'rclpy_importable': rclpy_importable, 'loaded_blocked': loaded,
                   'refused': RosBlocker.refused, 'i2c_modules': i2c}, f)

atexit.register(report)
'''

CLI = BLOCKER + r'''
from i2c_ros.cli import main
sys.exit(main(sys.argv[1:]))
'''

WRITE = BLOCKER + r'''
from i2c_ros.bag.reader import open_bag
from i2c_ros.bag.writer import McapRecorder

source, target = sys.argv[1:3]
reader = open_bag(source)
with McapRecorder(target) as out:
    for name, info in reader.topics().items():
        out.add_topic(name, info.schema_name)
    for name, record in reader.read_metadata().items():
        out.add_metadata(name, record)
    for m in reader.messages():
        out.write(m.topic, m.data, m.log_time, m.publish_time)
'''


def run_blocked(script: str, args: list[str], tmp_path: Path,
                name: str) -> tuple[subprocess.CompletedProcess[str], dict]:
    """Run ``script`` with ROS blocked; return the process and the blocker's report."""
    report = tmp_path / f'{name}.block.json'
    env = {**os.environ, 'BLOCK_REPORT': str(report), 'MPLBACKEND': 'Agg'}
    proc = subprocess.run([sys.executable, '-c', script, *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=180)
    assert report.exists(), proc.stderr
    return proc, json.loads(report.read_text())


def assert_ros_was_blocked(block: dict) -> None:
    assert importlib.util.find_spec('rclpy') is not None, 'rclpy must be there to be blocked'
    assert block['rclpy_importable'] is False
    assert block['loaded_blocked'] == []
    assert 'rclpy' in block['refused']
    assert 'i2c_ros.analysis.analyze' in block['i2c_modules'] or 'i2c_ros.bag.writer' in \
        block['i2c_modules']


def expected_summary(bag: Path) -> dict:
    """The analysis of the same bag in this process, where ROS can be imported."""
    return json.loads(analyze_bag(bag).to_json())


@pytest.mark.parametrize('which', ['mcap', 'rosbags'])
def test_analyze_plots_and_report_without_ros(which: str, run: Run, mcap_bag: Path,
                                              rosbags_bag: Path, tmp_path: Path) -> None:
    bag = mcap_bag if which == 'mcap' else rosbags_bag
    plots, report = tmp_path / 'plots', tmp_path / 'report.html'
    proc, block = run_blocked(CLI, ['analyze', str(bag), '--json', '--plots', str(plots),
                                    '--report', str(report)], tmp_path, which)
    assert proc.returncode == 0, proc.stderr
    assert_ros_was_blocked(block)
    assert 'i2c_ros.analysis.plots' in block['i2c_modules']
    summary = json.loads(proc.stdout)
    assert summary == expected_summary(bag)
    assert summary['task'] == 'pendulum' and summary['truncated'] is False
    assert summary['state_count'] == run.n and summary['command_count'] == run.n
    assert summary['cost'] > 0 and summary['time_to_upright_s'] is not None
    assert summary['solve_ms_p50'] is not None and summary['diagnostics_count'] > 0
    assert summary['plan_count'] > 0 and summary['command_sigma_mean'] is not None
    if which == 'mcap':
        assert summary['planner_parameters'] == {'task': 'pendulum', 'horizon': 100,
                                                 'mode': 'expert', 'iterations_per_replan': 3,
                                                 'alpha0': 0.01}
        assert set(summary['planner_parameters']) == set(PARAMETERS)
    figures = sorted(plots.glob('*.png'))
    assert len(figures) == len(FIGURES)
    for figure in figures:
        data = figure.read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 5000
    assert report.read_text().count('data:image/png;base64,') == len(FIGURES)


def test_writer_without_ros_round_trips_a_bag(mcap_bag: Path, tmp_path: Path) -> None:
    copy = tmp_path / 'copy.mcap'
    proc, block = run_blocked(WRITE, [str(mcap_bag), str(copy)], tmp_path, 'write')
    assert proc.returncode == 0, proc.stderr
    assert_ros_was_blocked(block)
    assert 'i2c_ros.bag.writer' in block['i2c_modules']
    original, copied = expected_summary(mcap_bag), expected_summary(copy)
    assert copied['message_count'] == original['message_count'] > 0
    for s in (original, copied):
        s.pop('bag')
    assert copied == original
    proc, block = run_blocked(CLI, ['analyze', str(copy), '--json'], tmp_path, 'copy')
    assert proc.returncode == 0, proc.stderr
    assert_ros_was_blocked(block)
    assert json.loads(proc.stdout)['cost'] == original['cost']


def test_replay_without_ros_is_one_line(mcap_bag: Path, tmp_path: Path) -> None:
    proc, block = run_blocked(CLI, ['replay', str(mcap_bag)], tmp_path, 'replay')
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert 'needs ROS 2' in proc.stderr and 'Traceback' not in proc.stderr
    assert block['rclpy_importable'] is False and block['loaded_blocked'] == []
