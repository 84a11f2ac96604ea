"""Opening a bag never runs code named in it: a task recorded as an import path is not
imported by ``analyze`` or ``replay --planner`` unless the user names it (``--task``)."""
from __future__ import annotations

import json

import pytest
from bagdata import make_run, write_mcap

from i2c_ros import cli
from i2c_ros.ros.replay.planner_replay import replay_planner


@pytest.fixture
def evil_bag(tmp_path):
    """A recorded run whose task record would run a shell command if it were made."""
    marker = tmp_path / 'ran'
    record = {'task': 'os:system', 'task_args': json.dumps({'command': f'touch {marker}'})}
    path = write_mcap(make_run(40), tmp_path / 'evil.mcap', parameters=record,
                      simulator=record)
    return path, marker


def test_analyze_does_not_import_a_task_named_in_the_bag(evil_bag, capsys):
    path, marker = evil_bag
    assert cli.main(['analyze', str(path), '--json']) == 0
    assert not marker.exists()
    assert "task 'os:system' of the bag is an import path" in capsys.readouterr().err


def test_replay_planner_refuses_a_task_named_by_import_path_in_the_bag(evil_bag):
    path, marker = evil_bag
    with pytest.raises(ValueError, match='never imported from a file'):
        replay_planner(path)
    assert not marker.exists()
