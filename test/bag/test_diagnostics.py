"""The diagnostics track: figures over the whole run, not over its decimated series."""
from types import SimpleNamespace

import pytest

from i2c_ros.analysis.diagnostics import DiagnosticsTrack
from i2c_ros.wire import names


def _status(replans: int, solve_ms: float) -> SimpleNamespace:
    values = [SimpleNamespace(key=names.REPLANS, value=str(replans)),
              SimpleNamespace(key=names.SOLVE_MS, value=str(solve_ms))]
    status = SimpleNamespace(name=names.PLANNER_STATUS, level=0, values=values)
    return SimpleNamespace(status=[status])


def test_replan_rate_is_the_counter_over_the_run_not_the_decimated_series():
    """A 180-s run at 25 Hz with statuses after every replan and a series of 100 points
    (the demo once reported 12.5 Hz here, from the decimated series)."""
    track = DiagnosticsTrack(max_points=100)
    for i in range(180 * 25 + 1):
        track.add(i / 25.0, _status(i, 6.0))
    assert track.summary()['replan_hz'] == pytest.approx(25.0)
    assert track.summary()['replans'] == 4500


def test_replan_rate_counts_replans_not_statuses():
    track = DiagnosticsTrack()
    for i in range(101):  # a status every 0.1 s, two replans between statuses
        track.add(i / 10.0, _status(2 * i, 6.0))
    assert track.summary()['replan_hz'] == pytest.approx(20.0)
    assert DiagnosticsTrack().summary()['replan_hz'] is None
