"""Shared fixtures: small, fast tasks and private ROS domains."""
import fcntl
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from i2c_ros import tasks

DOMAIN_IDS = range(100, 231)
LOCK_DIR = Path(tempfile.gettempdir()) / 'i2c_ros-ros-domains'


def _lock_domain():
    """A ROS domain id from 100-230 held by an exclusive ``flock`` (concurrent runs differ)."""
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
def lock_domain():
    """A function that locks one more domain id; every lock is released at teardown."""
    held = []

    def lock():
        held.append(_lock_domain())
        return held[-1][0]

    try:
        yield lock
    finally:
        for _, handle in held:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()


@pytest.fixture
def ros_domain_id(lock_domain, monkeypatch):
    """A locked ROS domain id set as ROS_DOMAIN_ID, with localhost-only discovery."""
    domain = lock_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_STATIC_PEERS', raising=False)
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    return domain


def riccati_gains(A, B, Q, R, Qf, H):
    """Finite-horizon LQR ``u = -K_t x`` by the backward Riccati recursion: ``(K, P_0)``."""
    P = Qf
    gains = []
    for _ in range(H):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P = Q + A.T @ P @ (A - B @ K)
        P = 0.5 * (P + P.T)
        gains.append(K)
    return np.array(gains[::-1]), P


@pytest.fixture
def riccati():
    return riccati_gains


@pytest.fixture
def lq_system():
    A = np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.1], [0.05, 0.0, 0.98]])
    B = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.2]])
    Q = np.diag([1.0, 0.5, 2.0])
    R = np.diag([3.0, 7.0])
    Qf = np.diag([10.0, 5.0, 8.0])
    return A, B, Q, R, Qf


@pytest.fixture
def short_pendulum():
    return tasks.pendulum(horizon=30)
