"""Fixtures of the bag tests: synthetic bags (see :mod:`bagdata`) and private ROS domains.

The domain ids use the same lock files as ``test/ros/conftest.py`` (100-230, one exclusive
``flock`` per id), so concurrent test runs never share a domain.
"""
from __future__ import annotations

import fcntl
import os
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bagdata import Run, make_run, write_mcap, write_rosbags  # noqa: E402

DOMAIN_IDS = range(100, 231)
LOCK_DIR = Path(tempfile.gettempdir()) / 'i2c_ros-ros-domains'


@pytest.fixture(scope='session')
def run() -> Run:
    return make_run()


@pytest.fixture(scope='session')
def rosbags_bag(run: Run, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_rosbags(run, tmp_path_factory.mktemp('rosbags') / 'bag')


@pytest.fixture(scope='session')
def mcap_bag(run: Run, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_mcap(run, tmp_path_factory.mktemp('mcap') / 'run.mcap')


def _lock_domain() -> tuple[int, object]:
    LOCK_DIR.mkdir(exist_ok=True)
    start = (os.getpid() * 7 + time.monotonic_ns() // 1000) % len(DOMAIN_IDS)
    for i in range(len(DOMAIN_IDS)):
        domain = DOMAIN_IDS[(start + i) % len(DOMAIN_IDS)]
        handle = open(LOCK_DIR / f'{domain}.lock', 'w')  # noqa: SIM115
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, handle
        except BlockingIOError:
            handle.close()
    pytest.fail('no free ROS domain id in 100-230')


@pytest.fixture
def ros_domain_ids(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[int]]:
    """Two locked ROS domain ids; the first is set as ROS_DOMAIN_ID (localhost discovery)."""
    held = [_lock_domain(), _lock_domain()]
    monkeypatch.setenv('ROS_DOMAIN_ID', str(held[0][0]))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_STATIC_PEERS', raising=False)
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    try:
        yield [d for d, _ in held]
    finally:
        for _, handle in held:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
