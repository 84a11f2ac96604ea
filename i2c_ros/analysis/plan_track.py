"""The plans of a run: their count, their mean length and a few of them for the plots.

``plan_count`` counts every plan message; ``plan_points_mean`` is the mean number of
points of the kept plans (at most ``max_plans``, evenly spread over the run, decoded only
when kept and the task is known).
"""
from __future__ import annotations

from typing import Any

from i2c_ros.analysis.result import Series
from i2c_ros.analysis.stats import Decimator, RunningStats
from i2c_ros.analysis.track import Plan, Track
from i2c_ros.bag.reader import BagMessage
from i2c_ros.wire import names


class PlanTrack(Track):
    """Count and a decimated sample of the plans (module docstring)."""

    def __init__(self, max_plans: int = 6) -> None:
        self.count = 0
        self._points = RunningStats()
        self._plans = Decimator(max_plans)

    def on_message(self, m: BagMessage, role: str) -> None:
        """Count every plan message, readable or not."""
        if role == names.PLAN_TOPIC:
            self.count += 1

    def on_plan(self, p: Plan) -> None:
        """Keep the plan's states when the sample takes it."""
        if not self._plans.offer() or p.task is None:
            return
        states = p.states()
        self._points.add(float(len(states)))
        self._plans.keep((p.t, states))

    def summary(self) -> dict[str, Any]:
        """The summary's plan keys."""
        return {'plan_count': self.count, 'plan_points_mean': self._points.scalar('mean')}

    def fill(self, series: Series) -> None:
        """Put the kept plans into ``series``."""
        series.plans = list(self._plans.items)


__all__ = ['PlanTrack']
