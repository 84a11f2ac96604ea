"""The harness's status figures of a scanned bag (made-up statuses)."""
from __future__ import annotations

from i2c_ros import tasks
from i2c_ros.analysis.scan import Scan
from i2c_ros.analysis.track import Status
from i2c_ros.reliability.bagscan import counter_change, planner_counter
from i2c_ros.wire import names


def _status(t_s: float, name: str, refused: int) -> Status:
    return Status(t_s, name, 0, {names.REJECTED_GOALS: str(refused)})


def test_a_planner_counter_is_read_from_its_last_status_before_a_time():
    planner = f'/planner_node: {names.PLANNER_STATUS}'
    other = f'/i2c_ros/{names.SIMULATOR_STATUS}'
    s = Scan('made-up', tasks.pendulum(), statuses=[
        _status(1.0, planner, 2), _status(2.0, other, 50), _status(3.0, planner, 7)])
    assert planner_counter(s, names.REJECTED_GOALS, 0.5e9) == 0  # before any status
    assert planner_counter(s, names.REJECTED_GOALS, 2.5e9) == 2  # the simulator's ignored
    assert planner_counter(s, names.REJECTED_GOALS, 4e9) == 7
    assert counter_change(s, names.REJECTED_GOALS, 2.5e9, 4e9) == 5
