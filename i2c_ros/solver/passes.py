"""The grouped arguments of the compiled E-step: named tuples that numba passes as values.

A pass over a horizon ``H`` (method section 2) is described by the model
(:class:`Model`, the functions of :mod:`i2c_ros.tasks.model` and their parameters), the
inference and prior settings (:class:`Settings`, sections 2-4), the cost factors
(:class:`Cost`, section 1, scaled by ``sqrt(alpha)``), the terminal treatment
(:class:`Terminal`, section 2 step 4 and section 6) and, for the EM loop, the M-step rule
(:class:`AlphaRule`, section 5). It writes into :class:`Pass` buffers and takes its
temporaries from :class:`Scratch` (allocated once per solve by :func:`scratch`).
"""
from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from i2c_ros.inference.rules import n_points
from i2c_ros.numerics.jit import kernel
from i2c_ros.solver.cells import workspace

Array = np.ndarray


class Model(NamedTuple):
    """Dynamics, features and Jacobians of the compiled-model contract, their parameters.

    ``jacobians``: whether the Jacobians are the model's (else stand-ins, not called).
    """

    dynamics: Any
    features: Any
    terminal_features: Any
    dynamics_jacobian: Any
    features_jacobian: Any
    params: Array
    jacobians: bool


class Settings(NamedTuple):
    """Inference rule and its parameters, prior mode, expert gate, the model's noise and bounds.

    The input bounds (docs/method.md, "Input bounds"): ``bounds`` a ``BOUNDS_*`` code,
    ``lo``, ``hi`` the box; under ``BOUNDS_NUV`` the box factor of each cell and input,
    ``box_mean``, ``box_var`` (``(H, nu)``, :mod:`i2c_ros.solver.box_prior`), re-estimated by
    the caller before each pass with ``box_weight`` (also under ``BOUNDS_ACTIVE``,
    :mod:`i2c_ros.solver.active_set`); empty otherwise. ``margin``: the smooth clip's
    margin fraction under ``BOUNDS_SMOOTH`` (:mod:`i2c_ros.solver.smooth_clip`).
    """

    rule: int
    prm: Array        # [ut_alpha, ut_beta, ut_kappa, linearize_eps]
    mode: int
    gate: int
    threshold: float  # chi-squared quantile of the gate
    noise: Array      # (nx, nx) planner model process noise Sigma_eta
    bounds: int = 0   # constants.BOUNDS_*
    lo: Array = np.zeros(0)
    hi: Array = np.zeros(0)
    box_weight: Array = np.zeros(0)      # (nu,)
    box_mean: Array = np.zeros((0, 0))   # (H, nu)
    box_var: Array = np.zeros((0, 0))
    margin: float = 0.0


class Cost(NamedTuple):
    """Square-root factors of the running and terminal weights, targets and weights."""

    F: Array       # (nz, r):  alpha W = F F'  (unscaled in the EM loop's input)
    zstar: Array   # (nz,)
    FT: Array      # (nzT, rT)
    zTstar: Array  # (nzT,)
    W: Array       # (nz, nz) running weight of the M-step
    Qf: Array      # (nzT, nzT) terminal weight of the M-step; empty: none


class Terminal(NamedTuple):
    """How the prediction of ``x_H`` becomes the terminal posterior (``TERMINAL_*``)."""

    kind: int
    mean: Array  # covariance-control target N(mean, cov) (section 6)
    cov: Array


class AlphaRule(NamedTuple):
    """The M-step for alpha (section 5): adaptive or not, damping ``c``, ceiling, ``n_obs``."""

    adaptive: bool
    damping: float
    ceiling: float
    n_obs: int


class Pass(NamedTuple):
    """Buffers of one forward-backward pass over a horizon ``H`` (joint dimension ``n``)."""

    mf: Array      # (H, n)     filtered joint after the cost update
    Sf: Array      # (H, n, n)
    mpred: Array   # (H, nx)    prediction of x_{t+1}
    Spred: Array   # (H, nx, nx)
    gain: Array    # (H, n, nx) smoother gain J_t
    ms: Array      # (H, n)     smoothed (posterior) joint
    Ss: Array      # (H, n, n)
    mT: Array      # (nx,)      terminal posterior
    ST: Array      # (nx, nx)
    weight: Array  # (H,)       controller weight w of the joint prior

    @classmethod
    def empty(cls, H: int, nx: int, nu: int) -> Pass:
        """Uninitialised buffers."""
        n = nx + nu
        return cls(np.empty((H, n)), np.empty((H, n, n)), np.empty((H, nx)),
                   np.empty((H, nx, nx)), np.empty((H, n, nx)), np.empty((H, n)),
                   np.empty((H, n, n)), np.empty(nx), np.empty((nx, nx)), np.empty(H))


class Scratch(NamedTuple):
    """Every temporary of a compiled pass (see :func:`scratch`)."""

    work: Array  # (WORK_SLOTS, d * d) of the per-cell kernels (linalg.matrix views)
    pts: Array   # joint points and their mean and covariance weights
    wm: Array
    wc: Array
    Z: Array     # running features at the joint points
    Y: Array     # dynamics at the joint points
    mz: Array    # moments of the features
    Sz: Array
    Csz: Array
    m_s: Array   # joint prior of the cell
    S_s: Array
    P: Array     # predicted state covariance before the noise
    Csx: Array
    cells: Array  # per-cell expected costs
    ptx: Array   # terminal point set and the moments of the terminal features
    zt: Array
    mzt: Array
    szt: Array
    czt: Array
    sel: Array   # selection patterns of the running and terminal factors
    selt: Array
    jd: Array    # the dynamics' Jacobian (nx, n) and that of z = [phi(x); u] (nz, n)
    jz: Array
    cols: Array  # (n,) integer scratch of the linearisation's moments and cost rows
    jcount: Array  # nonzero pattern of jz (jacobian_cost.row_pattern)
    jcols: Array
    U: Array     # (npt, nu) squashed inputs at the points (constants.BOUNDS_SQUASH)
    zs: Array    # (n,) a joint point with its input squashed


@kernel
def scratch(rule: int, H: int, nx: int, n: int, nz: int, nzt: int, r: int,
            rt: int) -> Scratch:
    """The temporaries of a compiled pass, allocated once per solve.

    ``jz`` holds the constant blocks of ``dz/ds`` (zero, and the identity of ``u``); the
    features' Jacobian fills its upper left block.
    """
    npt = n_points(rule, n)
    nptx = n_points(rule, nx)
    jz = np.zeros((nz, n))
    for i in range(n - nx):
        jz[nz - (n - nx) + i, nx + i] = 1.0
    return Scratch(workspace(n, nz, nzt), np.empty((npt, n)), np.empty(npt), np.empty(npt),
                   np.empty((npt, nz)), np.empty((npt, nx)), np.empty(nz), np.empty((nz, nz)),
                   np.empty((n, nz)), np.empty(n), np.empty((n, n)), np.empty((nx, nx)),
                   np.empty((n, nx)), np.empty(H), np.empty((nptx, nx)),
                   np.empty((nptx, nzt)), np.empty(nzt), np.empty((nzt, nzt)),
                   np.empty((nx, nzt)), np.empty(r, np.int64), np.empty(rt, np.int64),
                   np.empty((nx, n)), jz, np.empty(n, np.int64), np.empty(nz, np.int64),
                   np.empty((nz, n), np.int64), np.empty((npt, n - nx)), np.empty(n))
