"""Which tasks have visual points for ``plan_markers``: none drawn from joint angles."""
from __future__ import annotations

import dataclasses

import numpy as np

from i2c_ros import tasks
from i2c_ros.ros import markers


def test_the_pendulum_and_the_cartpole_draw_places_in_metres():
    tip = markers.visual_points(tasks.pendulum())(np.array([[0.0, 0.0], [np.pi / 2, 0.0]]))
    assert tip.shape == (2, 1, 3)
    assert np.allclose(tip[0, 0], [0.0, 0.0, 1.0]) and np.allclose(tip[1, 0], [1.0, 0.0, 0.0])
    cart = markers.visual_points(tasks.cartpole())(np.array([[0.3, 0.0, 0.0, 0.0]]))
    assert np.allclose(cart[0, 0], [0.3, 0.0, 0.0]) and cart[0, 1, 2] > 0.5


def test_a_task_without_visual_points_draws_nothing():
    """A robot's state holds joint angles: never drawn as x, y, z in metres."""
    pendulum = tasks.pendulum()
    arm = dataclasses.replace(pendulum, name='two_link_arm')
    assert markers.visual_points(arm) is None
    assert markers.visual_points(tasks.make('linear_covariance')) is None


def test_a_task_subclass_gives_its_own_visual_points():
    @dataclasses.dataclass(frozen=True)
    class WithPoints(tasks.Task):
        def visual_points(self, xs: np.ndarray) -> np.ndarray:
            return np.stack([xs[:, :1] * 0.0 + 2.0, xs[:, :1], xs[:, :1] * 0.0], axis=-1)

    base = tasks.pendulum()
    task = WithPoints(**{f.name: getattr(base, f.name) for f in dataclasses.fields(base)})
    points = markers.visual_points(task)
    assert points is not None
    assert np.allclose(points(np.array([[0.5, 0.0]]))[0, 0], [2.0, 0.5, 0.0])
