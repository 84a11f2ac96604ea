"""The full scan of a bag (i2c_ros.analysis.scan) read by the analysis's own pass: every
state, command, plan and status with its times, against the synthetic run that made it."""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
from bagdata import STATE_DELAY_NS, Run, make_run, write_mcap

from i2c_ros.analysis.analyze import analyze_bag
from i2c_ros.analysis.scan import scan
from i2c_ros.bag.reader import BagError
from i2c_ros.tasks import TaskError
from i2c_ros.wire import names

BAD = 7
"""The command of this state is recorded with a NaN effort."""


@pytest.fixture(scope='module')
def nan_run() -> Run:
    run = copy.deepcopy(make_run(n=60, plan_every=5))
    stamp = {'sec': int(run.stamps[BAD]) // 10**9, 'nanosec': int(run.stamps[BAD]) % 10**9}
    for _, topic, payload in run.events:
        if topic == 'command' and payload['header']['stamp'] == stamp:
            payload['effort'] = [math.nan]
    return run


@pytest.fixture(scope='module')
def nan_bag(nan_run: Run, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_mcap(nan_run, tmp_path_factory.mktemp('scan') / 'nan.mcap')


def test_scan_keeps_every_message_with_its_times(nan_run: Run, nan_bag: Path):
    s = scan(nan_bag, 'pendulum')
    n = nan_run.n
    assert s.task.name == 'pendulum' and s.truncated is False
    assert s.counts == nan_run.topic_counts()
    np.testing.assert_array_equal(s.state_stamp, nan_run.stamps)  # header stamps
    np.testing.assert_array_equal(s.state_log, nan_run.stamps + STATE_DELAY_NS)
    np.testing.assert_allclose(s.states, nan_run.xs)
    order = np.argsort(nan_run.stamps + (nan_run.latency_ms * 1e6).astype(np.int64))
    assert s.commands.shape == (n, 1)  # in log order: a late command comes after the next
    assert s.command_stamp.tolist() == nan_run.stamps[order].tolist() != sorted(s.command_stamp)
    assert s.non_finite_commands() == 1
    bad = int(np.flatnonzero(order == BAD)[0])
    assert math.isnan(s.commands[bad, 0])
    good = order != BAD
    np.testing.assert_allclose(s.commands[good, 0], nan_run.us[order][good])
    np.testing.assert_allclose(s.round_trip_ms(), nan_run.latency_ms[order])
    assert s.plan_stamp == nan_run.stamps[::5].tolist()
    planner = [st for st in s.statuses if st.name == names.PLANNER_STATUS]
    assert len(planner) == n and planner[-1].values[names.REPLANS] == str(n)
    assert s.last_status(names.PLANNER_STATUS, before_ns=planner[1].t * 1e9)[
        names.REPLANS] == '1'
    assert s.metadata[names.PLANNER_PARAMETERS]['task'] == 'pendulum'
    assert s.summary() == {}  # no simulator summary record


def test_the_analysis_reads_the_same_states_and_skips_the_bad_command(nan_run: Run,
                                                                       nan_bag: Path):
    s = scan(nan_bag, 'pendulum')
    a = analyze_bag(nan_bag)
    assert a.summary['state_count'] == len(s.state_log) == nan_run.n
    assert a.summary['command_count'] == nan_run.n - 1
    assert any('non-finite' in w for w in a.summary['warnings'])
    np.testing.assert_allclose(a.series.states, s.states)


def test_scan_needs_a_known_task_and_a_bag(nan_bag: Path, tmp_path: Path):
    with pytest.raises(TaskError):
        scan(nan_bag, 'no_such_task')
    with pytest.raises(ValueError):
        scan(nan_bag, '')
    with pytest.raises(BagError):
        scan(tmp_path / 'missing.mcap', 'pendulum')
