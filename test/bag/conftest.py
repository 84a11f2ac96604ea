"""Fixtures of the bag tests: synthetic bags (see :mod:`bagdata`) and private ROS domains.

The domain ids come from the locks of ``test/conftest.py`` (100-230, one exclusive ``flock``
per id), so concurrent test runs never share a domain.
"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bagdata import Run, make_run, write_mcap, write_rosbags  # noqa: E402


@pytest.fixture(scope='session')
def run() -> Run:
    return make_run()


@pytest.fixture(scope='session')
def rosbags_bag(run: Run, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_rosbags(run, tmp_path_factory.mktemp('rosbags') / 'bag')


@pytest.fixture(scope='session')
def mcap_bag(run: Run, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_mcap(run, tmp_path_factory.mktemp('mcap') / 'run.mcap')


@pytest.fixture
def ros_domain_ids(ros_domain_id: int, lock_domain) -> list[int]:
    """Two locked ROS domain ids; the first is set as ROS_DOMAIN_ID (localhost discovery)."""
    return [ros_domain_id, lock_domain()]
