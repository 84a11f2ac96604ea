"""The stamp-trust rule (:mod:`i2c_ros.wire.stamps`), without ROS."""
from i2c_ros.wire.stamps import FUTURE_TOLERANCE_S, StampOrder, future_tolerance, untrusted

S = 10**9
NOW = 1000 * S


def test_a_stamp_is_judged_against_the_receivers_clock():
    assert untrusted(NOW - S // 2, NOW, 1.0, 0.1) is None
    assert untrusted(NOW + S // 20, NOW, 1.0, 0.1) is None
    assert 'ahead' in untrusted(NOW + S // 5, NOW, 1.0, 0.1)
    assert 'ago' in untrusted(NOW - 2 * S, NOW, 1.0, 0.1)
    assert untrusted(NOW - 2 * S, NOW, 0.0, 0.1) is None  # no age limit
    assert 'unset' in untrusted(0, NOW, 1.0, 0.1)
    assert untrusted(0, NOW, 1.0, 0.1, allow_unset=True) is None
    assert 'not set' in untrusted(NOW, 0, 1.0, 0.1)


def test_the_future_tolerance_is_at_most_half_the_timeout():
    assert future_tolerance(0.5) == FUTURE_TOLERANCE_S
    assert future_tolerance(0.05) == 0.025
    assert future_tolerance(0.0) == FUTURE_TOLERANCE_S


def test_order_refuses_older_stamps_and_forgets_one_from_a_clock_that_went_back():
    order = StampOrder()
    assert order.refuse(NOW, NOW, 0.1) is None
    order.adopt(NOW)
    assert order.refuse(NOW, NOW, 0.1) is not None
    assert order.refuse(NOW - 1, NOW, 0.1) is not None
    assert order.refuse(NOW + 1, NOW, 0.1) is None
    assert order.refuse(5 * S, 5 * S, 0.1) is None  # the clock restarted at 5 s
    assert order.last_ns == -1
