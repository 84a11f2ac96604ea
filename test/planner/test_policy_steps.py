"""How many steps a policy message carries: four replan periods and a margin, by default."""
import math

import pytest

from i2c_ros.planner.policy_steps import (
    AUTO,
    MARGIN_STEPS,
    WHOLE_HORIZON,
    needed_steps,
    steps_to_send,
)


@pytest.mark.parametrize('rate,dt,steps', [
    (25.0, 0.004, 44),   # the cartpole's config: 10 steps a period
    (50.0, 0.004, 24),   # the cartpole at 50 Hz: 5 steps a period
    (20.0, 0.05, 8),     # the pendulum, replanning every state
    (33.333333, 0.03, 8),  # the double pendulum: a period of one step (to rounding)
    (20.0, 0.002, 104),  # a 500 Hz arm replanned at 20 Hz
    (30.0, 0.004, 40),   # 8.33 steps a period: rounded up to 9
])
def test_four_replan_periods_of_steps_and_a_margin(rate, dt, steps):
    assert needed_steps(1.0 / rate, dt) == steps
    assert steps == 4 * math.ceil(1.0 / rate / dt - 1e-6) + MARGIN_STEPS
    assert steps_to_send(AUTO, 1.0 / rate, dt) == steps


def test_a_period_shorter_than_dt_still_covers_four_steps():
    assert needed_steps(0.001, 0.05) == 4 + MARGIN_STEPS


def test_zero_and_a_count_are_sent_as_they_are():
    assert steps_to_send(WHOLE_HORIZON, 0.04, 0.004) == 0
    assert steps_to_send(7, 0.04, 0.004) == 7


@pytest.mark.parametrize('period,dt', [(0.0, 0.004), (0.04, 0.0), (math.inf, 0.004),
                                       (math.nan, 0.004), (-0.04, 0.004)])
def test_bad_periods_are_refused(period, dt):
    with pytest.raises(ValueError, match='must be positive'):
        needed_steps(period, dt)


def test_a_setting_below_auto_is_refused():
    with pytest.raises(ValueError, match='>= -1'):
        steps_to_send(-2, 0.04, 0.004)
