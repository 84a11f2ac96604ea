"""One message in ``every`` per topic, the first included; other topics untouched."""
import pytest

from i2c_ros.bag.decimation import Decimation


def test_one_in_every_is_kept_from_the_first_on():
    d = Decimation()
    d.set(['/plan', '/policy'], 10)
    kept = [i for i in range(35) if d.keep('/plan')]
    assert kept == [0, 10, 20, 30]
    assert d.received == {'/plan': 35, '/policy': 0}
    assert d.keep('/policy') and not d.keep('/policy')  # counted per topic
    assert all(d.keep('/state') for _ in range(5)) and '/state' not in d.received
    assert (d.every('/plan'), d.every('/state')) == (10, 1)


def test_every_one_keeps_everything_and_zero_is_refused():
    d = Decimation()
    d.set(['/plan'], 1)
    assert all(d.keep('/plan') for _ in range(7))
    with pytest.raises(ValueError, match='>= 1'):
        d.set(['/plan'], 0)
