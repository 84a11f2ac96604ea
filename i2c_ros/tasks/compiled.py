"""Compiled dynamics and features of the built-in tasks (the fast path).

Numba kernels (``nogil``, cached, :mod:`i2c_ros.jit`) that mirror the numpy functions of
:mod:`pendulum`, :mod:`cartpole` and :mod:`linear` exactly; the solver's compiled E-step
calls them by model id so that the compiled code is cacheable between runs. They write
into the caller's buffers (which may be views of larger ones) and never allocate.

The sine and cosine of the angle are reused while consecutive points share it: the
sigma points along the Cholesky directions after the angle's (and most of the
linearisation stencil) leave the angle unchanged, so about half the evaluations repeat.
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.jit import leaf

PENDULUM = 0
CARTPOLE = 1
LINEAR = 2


@leaf
def dynamics(model: int, p: np.ndarray, x: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
    """``out[b] = f(x[b], u[b])`` for model ``model`` with parameters ``p``."""
    if model == PENDULUM:
        dt, m, length, d, g, lo, hi = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
        last, s = math.nan, 0.0
        for b in range(x.shape[0]):
            if x[b, 0] != last:
                last = x[b, 0]
                s = math.sin(last + math.pi)
            uc = min(max(u[b, 0], lo), hi)
            thdd = (-(3.0 * g / (2.0 * length)) * s
                    - d * x[b, 1] + 3.0 * uc / (m * length * length))
            thd = x[b, 1] + dt * thdd
            out[b, 0] = x[b, 0] + dt * thd
            out[b, 1] = thd
    elif model == CARTPOLE:
        dt, g, mc, mp, length, lo, hi = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
        mt = mc + mp
        last, s, c = math.nan, 0.0, 0.0
        for b in range(x.shape[0]):
            th, xd, thd = x[b, 1], x[b, 2], x[b, 3]
            uc = min(max(u[b, 0], lo), hi)
            if th != last:
                last = th
                s, c = math.sin(th), math.cos(th)
            thdd = (-mp * length * s * c * thd * thd + mt * g * s - uc * c) / (
                length * (4.0 / 3.0 * mt - mp * c * c))
            xdd = (mp * length * s * thd * thd - mp * length * thdd * c + uc) / mt
            out[b, 0] = x[b, 0] + dt * xd
            out[b, 1] = th + dt * thd
            out[b, 2] = xd + dt * xdd
            out[b, 3] = thd + dt * thdd
    else:
        nx, nu = int(p[0]), int(p[1])
        o_a = 3
        o_b = o_a + nx * nx
        o_c = o_b + nx * nu
        o_lo = o_c + nx
        o_hi = o_lo + nu
        for b in range(x.shape[0]):
            for i in range(nx):
                acc = p[o_c + i]
                for j in range(nx):
                    acc += p[o_a + i * nx + j] * x[b, j]
                for j in range(nu):
                    uc = min(max(u[b, j], p[o_lo + j]), p[o_hi + j])
                    acc += p[o_b + i * nu + j] * uc
                out[b, i] = acc


@leaf
def features(model: int, p: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """State features ``phi(x)`` (running and terminal are the same for built-ins)."""
    if model == PENDULUM or model == CARTPOLE:
        k = 0 if model == PENDULUM else 1
        last, s, c = math.nan, 0.0, 0.0
        for b in range(x.shape[0]):
            if x[b, k] != last:
                last = x[b, k]
                s, c = math.sin(last), math.cos(last)
            if model == PENDULUM:
                out[b, 0] = s
                out[b, 1] = c
                out[b, 2] = x[b, 1]
            else:
                out[b, 0] = x[b, 0]
                out[b, 1] = s
                out[b, 2] = c
                out[b, 3] = x[b, 2]
                out[b, 4] = x[b, 3]
    elif p[2] > 0.5:
        for b in range(x.shape[0]):
            for i in range(x.shape[1]):
                out[b, i] = x[b, i]
