"""The real-time request of the planner's control thread (:mod:`i2c_ros.ros.realtime`)."""
import subprocess
import sys
from pathlib import Path

import pytest

from i2c_ros.ros.realtime import request_fifo, scheduling


def test_a_granted_request_is_fifo_and_zero_asks_for_nothing():
    import threading

    result = {}

    def worker():
        result['refused'] = request_fifo(10)
        result['policy'] = scheduling()
        result['zero'] = request_fifo(0)

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join()
    if result['refused'] is not None:
        pytest.skip(f'SCHED_FIFO not permitted here: {result["refused"]}')
    assert result['policy'] == ('SCHED_FIFO', 10) and result['zero'] is None
    assert scheduling()[0] == 'SCHED_OTHER'  # only the one thread was changed


def test_the_fifo_request_is_refused_cleanly_without_the_right(tmp_path):
    """As an unprivileged user: one line saying why, normal scheduling kept."""
    code = ('import os\nfrom i2c_ros.ros.realtime import request_fifo, scheduling\n'
            'os.setgid(65534); os.setuid(65534)\n'
            'print(repr(request_fifo(50))); print(scheduling()); print(request_fifo(0))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60, cwd=tmp_path,
                         env={'PYTHONPATH': str(Path(__file__).resolve().parents[2])})
    if out.returncode != 0 and 'PermissionError' in out.stderr:
        pytest.skip('not root: cannot drop to an unprivileged user')
    assert out.returncode == 0, out.stderr
    reason, policy, none = out.stdout.splitlines()
    assert 'not permitted' in reason and 'CAP_SYS_NICE' in reason
    assert policy == "('SCHED_OTHER', 0)" and none == 'None'
    with pytest.raises(ValueError, match=r'\[0, 99\]'):
        request_fifo(100)
