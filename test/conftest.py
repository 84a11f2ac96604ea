"""Shared fixtures: small, fast tasks and private ROS domains.

Domain ids come from :class:`i2c_ros.ros.processes.DomainLock` (100-230, one exclusive
``flock`` per id), the same locks the demo and the replay take, so concurrent test runs,
demos and replays never share a domain. A test that takes a domain starts ROS nodes, so
it is marked ``ros`` whether or not its module says so: the suite runs those one at a
time, after the others (``scripts/run-tests.sh``).
"""
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from i2c_ros.numerics import jit
from i2c_ros.ros.processes import CLEARED_VARIABLES, DomainError, DomainLock, private_ros_env

jit.setup()  # the test run is an entry point: numba is set up before any kernel is defined

DOMAIN_FIXTURES = ('lock_domain', 'ros_domain_id', 'ros_domain_ids')


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark every test that takes a ROS domain (it starts nodes) as ``ros``."""
    for item in items:
        if any(name in getattr(item, 'fixturenames', ()) for name in DOMAIN_FIXTURES):
            item.add_marker(pytest.mark.ros)


@pytest.fixture
def lock_domain() -> Iterator[Callable[[], int]]:
    """A function that locks one more domain id; every lock is released at teardown."""
    held: list[DomainLock] = []

    def lock() -> int:
        try:
            held.append(DomainLock())
        except DomainError as err:
            pytest.fail(str(err))
        return held[-1].domain_id

    try:
        yield lock
    finally:
        for domain in held:
            domain.release()


@pytest.fixture
def ros_domain_id(lock_domain: Callable[[], int], monkeypatch: pytest.MonkeyPatch) -> int:
    """A locked ROS domain id set as ROS_DOMAIN_ID, with localhost-only discovery."""
    domain = lock_domain()
    for name, value in private_ros_env(domain, base={}).items():
        monkeypatch.setenv(name, value)
    for name in CLEARED_VARIABLES:
        monkeypatch.delenv(name, raising=False)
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
    from i2c_ros import tasks

    return tasks.pendulum(horizon=30)


@pytest.fixture(scope='session')
def solutions():
    """Short pendulum and cartpole solves (15 iterations), by name: ``(task, solution)``."""
    from i2c_ros import I2C, tasks

    out = {}
    for name, task in (('pendulum', tasks.pendulum(horizon=60)),
                       ('cartpole', tasks.cartpole(horizon=100))):
        out[name] = (task, I2C(task).solve(iterations=15))
    return out
