"""The diagnostics track: figures over the whole run, not over its decimated series."""
from types import SimpleNamespace

import pytest

from i2c_ros.analysis.diagnostics import DiagnosticsTrack
from i2c_ros.analysis.track import Status
from i2c_ros.wire import names


def _status(replans: int, solve_ms: float) -> SimpleNamespace:
    values = [SimpleNamespace(key=names.REPLANS, value=str(replans)),
              SimpleNamespace(key=names.SOLVE_MS, value=str(solve_ms))]
    status = SimpleNamespace(name=names.PLANNER_STATUS, level=0, values=values)
    return SimpleNamespace(status=[status])


def _add(track: DiagnosticsTrack, t: float, msg: SimpleNamespace) -> None:
    """Hand the track a ``DiagnosticArray``'s statuses as the bag pass reads them."""
    track.on_statuses(t, [Status(t, s.name, s.level, {kv.key: kv.value for kv in s.values})
                          for s in msg.status])


def test_replan_rate_is_the_counter_over_the_run_not_the_decimated_series():
    """A 180-s run at 25 Hz with statuses after every replan and a series of 100 points
    (the demo once reported 12.5 Hz here, from the decimated series)."""
    track = DiagnosticsTrack(max_points=100)
    for i in range(180 * 25 + 1):
        _add(track, i / 25.0, _status(i, 6.0))
    assert track.summary()['replan_hz'] == pytest.approx(25.0)
    assert track.summary()['replans'] == 4500


def test_replan_rate_counts_replans_not_statuses():
    track = DiagnosticsTrack()
    for i in range(101):  # a status every 0.1 s, two replans between statuses
        _add(track, i / 10.0, _status(2 * i, 6.0))
    assert track.summary()['replan_hz'] == pytest.approx(20.0)
    assert DiagnosticsTrack().summary()['replan_hz'] is None


def test_solve_time_is_the_planners_own_over_every_replan():
    """A status once a second carries the run's percentiles; its ``solve_ms`` is one replan."""
    track = DiagnosticsTrack()
    for i in range(10):
        status = _status(20 * i, 6.0)
        status.status[0].values += [
            SimpleNamespace(key=names.SOLVE_MS_P50, value='2.5'),
            SimpleNamespace(key=names.SOLVE_MS_P99, value=str(9.0 + i)),
            SimpleNamespace(key=names.SOLVE_MS_MAX, value='30.0')]
        _add(track, float(i), status)
    summary = track.summary()
    assert (summary['solve_ms_p50'], summary['solve_ms_p99'], summary['solve_ms_max']) == \
        (2.5, 18.0, 30.0)
    sampled = DiagnosticsTrack()
    for i in range(10):
        _add(sampled, float(i), _status(20 * i, 6.0 + i))
    assert sampled.summary()['solve_ms_max'] == 15.0
    assert sampled.summary()['solve_ms_p50'] == pytest.approx(10.5)


def test_the_executors_last_status_is_kept_apart_from_the_planners():
    track = DiagnosticsTrack()
    assert track.summary()['executor_status'] is None
    for i, name in enumerate((names.EXECUTOR_STATUS, f'/ns/{names.EXECUTOR_STATUS}')):
        track.on_statuses(float(i), [Status(float(i), name, 0, {'commands': str(10 * i)})])
    track.on_statuses(2.0, [Status(2.0, names.PLANNER_STATUS, 0, {'commands': '7'})])
    summary = track.summary()
    assert summary['executor_status'] == {'commands': '10'}
    assert summary['planner_status'] == {'commands': '7'}
    assert summary['diagnostics_count'] == 1  # the executor's are not planner reports
