"""reliability.md from the parts' JSON files: an older file is said so, the goals checks fail
on what they guard."""
from __future__ import annotations

import json
from pathlib import Path

from i2c_ros.reliability import report

GOALS = {'task': 'ur5_reach', 'seed': 0, 'rate_hz': 50.0, 'load_average': ['1', '1'],
         'bad_goals': {'sent': 500, 'by_kind': {'beyond_reach': 500}},
         'refused_by_planner': 490, 'taken_by_planner': 0, 'dropped_by_the_queue': 10,
         'good_goal': {'position': [0.45, 0.2, 0.35], 'tolerance_m': 0.005,
                       'time_to_reach_s': 0.5, 'error_before_fuzz_m': 0.001,
                       'max_error_during_fuzz_m': 0.003, 'error_at_end_m': 0.001,
                       'reached_at_end': True},
         'max_command_step_during_fuzz_nm': 10.0,
         'max_command_step_in_the_hold_before_nm': 9.0, 'control_lost_during_fuzz_s': 0.03,
         'solver_failures': 0, 'non_finite_commands': 0, 'nodes_alive_at_the_end': True,
         'exit_codes': {'planner_node': 0, 'simulator_node': 0}, 'tracebacks': 0}


def test_the_goals_checks_pass_and_fail_on_what_they_guard():
    assert all(ok for _, ok in report.checks('goals', GOALS))
    for change in ({'taken_by_planner': 1}, {'non_finite_commands': 2},
                   {'good_goal': {**GOALS['good_goal'], 'max_error_during_fuzz_m': 0.02}},
                   {'good_goal': {**GOALS['good_goal'], 'reached_at_end': False}},
                   {'refused_by_planner': 100}):
        failed = [text for text, ok in report.checks('goals', {**GOALS, **change}) if not ok]
        assert len(failed) == 1, (change, failed)


def test_a_part_written_by_an_older_harness_is_said_so(tmp_path: Path):
    folder = tmp_path / 'reliability'
    folder.mkdir()
    (folder / 'goals.json').write_text(json.dumps(GOALS))
    (folder / 'faults.json').write_text(json.dumps({'stall': {}, 'planner_kill': {},
                                                    'simulator_kill': {}}))
    text = report.write(tmp_path).read_text()
    assert 'written by an older version of the harness' in text
    assert 'run `i2c-ros reliability faults`' in text
    assert '## Bad goals into a running arm' in text and '- pass: no bad goal taken' in text
