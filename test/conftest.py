"""Shared fixtures: small, fast tasks."""
import numpy as np
import pytest

from i2c_ros import tasks


def riccati_gains(A, B, Q, R, Qf, H):
    """Finite-horizon LQR gains ``u = -K_t x`` by the backward Riccati recursion."""
    P = Qf
    gains = []
    for _ in range(H):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P = Q + A.T @ P @ (A - B @ K)
        P = 0.5 * (P + P.T)
        gains.append(K)
    return np.array(gains[::-1])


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
