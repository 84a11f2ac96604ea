"""Smoke runs of each part of the reliability harness (``i2c-ros reliability PART --quick``):
real nodes over DDS, every check of the part passing, the figures in the JSON and in
``reliability.md``. The long runs (the 30-min soak) are not part of the suite."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from i2c_ros.bag.reader import open_bag

pytestmark = [pytest.mark.ros, pytest.mark.slow]
REPO = Path(__file__).resolve().parents[2]


def harness(part: str, tmp_path: Path, domain: int) -> dict:
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(
        p for p in (str(REPO), os.environ.get('PYTHONPATH')) if p)}
    out = subprocess.run(
        [sys.executable, '-m', 'i2c_ros.cli', 'reliability', part, '--quick',
         '--results', str(tmp_path / 'results'), '--work', str(tmp_path / 'work'),
         '--domain-id', str(domain)], capture_output=True, text=True, timeout=600, env=env)
    assert out.returncode == 0, out.stdout + out.stderr[-4000:]
    assert 'FAIL' not in out.stdout and f'[{part} ' in out.stderr  # progress lines
    text = (tmp_path / 'results' / 'reliability.md').read_text()
    assert 'Command: `' in text and '- pass:' in text and '- FAIL' not in text
    figures = json.loads((tmp_path / 'results' / 'reliability' / f'{part}.json').read_text())
    assert figures['meta']['machine']
    return figures


def test_soak_smoke(tmp_path, ros_domain_id):
    r = harness('soak', tmp_path, ros_domain_id)
    assert r['published']['state'] == r['recorded']['state'] > 100
    assert r['published']['command'] == r['recorded']['command'] > 100
    assert r['memory']['planner']['start_mib'] > 50 and r['per_minute']
    assert r['planner']['overruns'] is not None
    # the planner's parameters are in the bag (its unset joint_names once kept them out)
    metadata = open_bag(tmp_path / 'work' / 'soak' / 'soak-pendulum.mcap').read_metadata()
    recorded = metadata['i2c_ros.planner_parameters']
    assert json.loads(recorded['horizon']) == 100 and json.loads(recorded['task']) == 'pendulum'


def test_faults_smoke(tmp_path, ros_domain_id):
    """One run passes every check of the faults part (each check, and how it fails on the
    broken behaviour: test/reliability/test_faults.py)."""
    r = harness('faults', tmp_path, ros_domain_id)
    pk, sk = r['planner_kill'], r['simulator_kill']
    assert r['command_timeout_s'] < pk['command_age_when_zeroed_s'] <= r['zero_bound_s']
    assert pk['zero_held_until_new_planner'] and sk['bag_truncated'] is True
    assert sk['first_replan_cold'] and sk['new_states_left_unanswered'] >= 1


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which('ip') is None,
                    reason='network namespaces need root and iproute2')
def test_twohosts_smoke(tmp_path, ros_domain_id):
    r = harness('twohosts', tmp_path, ros_domain_id)
    assert [run['condition'] for run in r['runs']][0] == 'no loss'
    assert r['runs'][0]['upright_at_end'] is True
    assert r['namespaces_left'] == []


def test_fuzz_smoke(tmp_path, ros_domain_id):
    r = harness('fuzz', tmp_path, ros_domain_id)
    assert r['live']['states']['sent'] == 300
    assert r['live']['states']['refused_by_planner'] > 100
    assert r['live']['params']['known']['/planner_node'] > 20
    assert r['files']['by_command']['analyze --json']['runs'] == 30


def test_goals_smoke(tmp_path, ros_domain_id):
    """Bad goals of every kind into a UR5 holding a good one: none taken, the good goal held
    (each kind refused for its reason: test/ros/test_goal_fuzz.py)."""
    r = harness('goals', tmp_path, ros_domain_id)
    assert r['bad_goals']['sent'] == 60 and len(r['bad_goals']['by_kind']) == 13
    assert r['taken_by_planner'] == 0 and r['refused_by_planner'] >= 30
    assert r['good_goal']['time_to_reach_s'] is not None
