"""Names and codes shared by the solver's modules, and its error type (a leaf module).

Controller modes and expert gates of the joint prior (method sections 2 and 4),
the terminal treatments of the E-step (section 2, step 4; section 6), the covariance-control
schedules (section 6) and the status codes that compiled kernels return. Importing this
module imports nothing of the solver, so the E-step, covariance control, the EM loop and
the front ends (ROS parameters, CLI) can all depend on it without a circle.
"""
from __future__ import annotations

FF = 0
FB = 1
EXPERT = 2
MODES = {'open_loop': FF, 'feedback': FB, 'expert': EXPERT}

GATE_CHI2 = 0
GATE_SOFT = 1
GATES = {'chi2': GATE_CHI2, 'soft': GATE_SOFT}

TERMINAL_COST = 0
TERMINAL_TARGET = 1
TERMINAL_COST_UNSMOOTHED = 2

SCHEDULES = ('anneal', 'exact')
OPT_SCHEDULES = ('expert', 'open_loop_first', 'tempered', 'best')
"""Optimisation schedules of a cold expert-mode solve (:mod:`i2c_ros.solver.schedule`)."""
EXECUTION_GATES = ('posterior', 'induced')
"""Regions of the expert gate at run time (:mod:`i2c_ros.solver.induced`)."""

BOUNDS_CLIP = 0
BOUNDS_CLAMP = 1
BOUNDS_NUV = 2
BOUNDS_SQUASH = 3
BOUNDS_ACTIVE = 4
BOUNDS_SMOOTH = 5
INPUT_BOUNDS = {'clip': BOUNDS_CLIP, 'clamp': BOUNDS_CLAMP, 'nuv': BOUNDS_NUV,
                'squash': BOUNDS_SQUASH, 'active': BOUNDS_ACTIVE, 'smooth': BOUNDS_SMOOTH}
"""How the input bounds ``[u_min, u_max]`` enter the inference (docs/method.md,
"Input bounds"): ``clip`` only the saturation inside the dynamics; ``clamp`` that and
the controller clamped when it is read out (:mod:`i2c_ros.solver.clamp`); ``nuv`` a box
prior on the inputs re-estimated each iteration, then clamped
(:mod:`i2c_ros.solver.box_prior`); ``squash`` inference on ``v`` with
``u = squash(v)`` inside ``[u_min, u_max]`` (:mod:`i2c_ros.solver.squash`); ``active``
the box factor only on the inputs on or past a bound (an active set re-estimated each
iteration, :mod:`i2c_ros.solver.active_set`), then clamped; ``smooth`` as ``squash`` with
the smooth clip, the identity inside the box's margins (:mod:`i2c_ros.solver.smooth_clip`)."""

OK = 0
NOT_PD = 1
NOT_FINITE = 2


class SolverError(RuntimeError):
    """The E-step met a non-positive-definite covariance or a non-finite value."""


def status_message(status: int) -> str:
    """What a non-OK status code of a compiled pass means, for :class:`SolverError`."""
    if status == NOT_PD:
        return 'a covariance lost positive definiteness'
    if status == NOT_FINITE:
        return 'the posterior became non-finite'
    return f'unknown status {status}'
