"""The squashed input: inference on ``v`` with ``u = squash(v)`` inside the bounds.

docs/method.md, "Input bounds": with ``c = (u_min + u_max) / 2`` and the half-width
``h = (u_max - u_min) / 2``, ``u = c + h tanh((v - c) / h)``; for symmetric bounds this is
``u_max tanh(v / u_max)``. It is the identity to first order at the centre (slope 1) and
maps every ``v`` strictly inside ``[u_min, u_max]``, so whatever the posterior over ``v``,
the input it stands for respects the bounds. An input whose bounds are not both finite is
not squashed. The E-step (:mod:`i2c_ros.solver.estep`, :mod:`i2c_ros.solver.plain`) applies
the map where the model and the cost read an input: in the dynamics and in the input
features of ``g(x, u) = [phi(x); u]``, so the cost stays the task's ``J`` of ``u``.
:func:`input_space` reads the controller over ``u`` out of the one over ``v``.

The rule ``smooth`` is the same machinery with another map, the smooth clip
(:mod:`i2c_ros.solver.smooth_clip`): :func:`input_map` and :func:`input_map_slope` pick the
map from the ``BOUNDS_*`` code, and the batch functions take the code and the smooth
clip's margin fraction (``squash`` by default).
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.numerics.jit import inline, leaf
from i2c_ros.solver.constants import BOUNDS_SMOOTH, BOUNDS_SQUASH
from i2c_ros.solver.smooth_clip import (
    smooth_clip,
    smooth_clip_inputs,
    smooth_clip_slope,
    smooth_clip_slopes,
    smooth_unclip,
)

EDGE = 1.0 - 1e-9
"""How close to a bound :func:`unsquash` maps an input on or beyond it (a fraction of ``h``)."""


@inline
def squash(v: float, lo: float, hi: float) -> float:
    """``c + h tanh((v - c) / h)``; ``v`` itself where a bound is infinite."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return v
    c = 0.5 * (lo + hi)
    h = 0.5 * (hi - lo)
    return c + h * math.tanh((v - c) / h)


@inline
def squash_slope(v: float, lo: float, hi: float) -> float:
    """``du / dv = 1 - tanh((v - c) / h)^2``; 1 where a bound is infinite."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 1.0
    th = math.tanh((v - 0.5 * (lo + hi)) / (0.5 * (hi - lo)))
    return 1.0 - th * th


@inline
def mapped(kind: int) -> bool:
    """Whether the rule ``kind`` infers ``v`` with ``u`` a map of it (``squash``, ``smooth``)."""
    return kind == BOUNDS_SQUASH or kind == BOUNDS_SMOOTH


@inline
def input_map(kind: int, v: float, lo: float, hi: float, margin: float) -> float:
    """``u`` of ``v`` under the rule ``kind`` (the smooth clip for ``smooth``, or squash)."""
    if kind == BOUNDS_SMOOTH:
        return smooth_clip(v, lo, hi, margin)
    return squash(v, lo, hi)


@inline
def input_map_slope(kind: int, v: float, lo: float, hi: float, margin: float) -> float:
    """``du / dv`` of :func:`input_map`."""
    if kind == BOUNDS_SMOOTH:
        return smooth_clip_slope(v, lo, hi, margin)
    return squash_slope(v, lo, hi)


@leaf
def squash_rows(V: np.ndarray, lo: np.ndarray, hi: np.ndarray, U: np.ndarray,
                kind: int, margin: float) -> None:
    """``U[b, i] = input_map(kind, V[b, i])`` for a batch of inputs."""
    for b in range(V.shape[0]):
        for i in range(V.shape[1]):
            U[b, i] = input_map(kind, V[b, i], lo[i], hi[i], margin)


def squash_inputs(v: np.ndarray, lo: np.ndarray, hi: np.ndarray, kind: int = BOUNDS_SQUASH,
                  margin: float = 0.0) -> np.ndarray:
    """:func:`input_map` on inputs with leading batch axes (numpy)."""
    v = np.asarray(v, dtype=float)
    if kind == BOUNDS_SMOOTH:
        return smooth_clip_inputs(v, lo, hi, margin)
    flat = np.ascontiguousarray(v.reshape(-1, v.shape[-1]))
    out = np.empty_like(flat)
    squash_rows(flat, np.asarray(lo, float), np.asarray(hi, float), out, BOUNDS_SQUASH, 0.0)
    return out.reshape(v.shape)


def squash_slopes(v: np.ndarray, lo: np.ndarray, hi: np.ndarray, kind: int = BOUNDS_SQUASH,
                  margin: float = 0.0) -> np.ndarray:
    """:func:`input_map_slope` on inputs with leading batch axes (numpy)."""
    v = np.asarray(v, dtype=float)
    if kind == BOUNDS_SMOOTH:
        return smooth_clip_slopes(v, lo, hi, margin)
    lo, hi = np.broadcast_to(lo, v.shape[-1:]), np.broadcast_to(hi, v.shape[-1:])
    finite = np.isfinite(lo) & np.isfinite(hi)
    a, b = np.where(finite, lo, -1.0), np.where(finite, hi, 1.0)
    th = np.tanh((v - 0.5 * (a + b)) / (0.5 * (b - a)))
    return np.where(finite, 1.0 - th * th, 1.0)


def unsquash(u: np.ndarray, lo: np.ndarray, hi: np.ndarray, kind: int = BOUNDS_SQUASH,
             margin: float = 0.0) -> np.ndarray:
    """The ``v`` with ``input_map(kind, v) = u`` (a bound or beyond: just inside)."""
    if kind == BOUNDS_SMOOTH:
        return smooth_unclip(u, lo, hi, margin)
    u = np.asarray(u, dtype=float)
    lo, hi = np.broadcast_to(lo, u.shape[-1:]), np.broadcast_to(hi, u.shape[-1:])
    finite = np.isfinite(lo) & np.isfinite(hi)
    c = 0.5 * (np.where(finite, lo, 0.0) + np.where(finite, hi, 0.0))
    h = np.where(finite, 0.5 * (np.where(finite, hi, 1.0) - np.where(finite, lo, -1.0)), 1.0)
    inner = c + h * np.arctanh(np.clip((u - c) / h, -EDGE, EDGE))
    return np.where(finite, inner, u)


def input_space(K: np.ndarray, k: np.ndarray, Sigma: np.ndarray, mx: np.ndarray,
                mv: np.ndarray, Sv: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                kind: int = BOUNDS_SQUASH, margin: float = 0.0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The controller and input marginal over ``u`` from those over ``v`` (first order).

    With ``D_t = diag(map'(mv_t))`` (the map of ``kind``, :func:`input_map`):
    ``K_u = D K_v``, ``mu = map(mv)``, ``k_u = mu - K_u mx``, ``Sigma_u = D Sigma_v D``,
    ``Su = D Sv D``. An input deep in saturation has ``D = 0``: no feedback, as box-DDP's
    clamped rows.
    """
    del k
    mu = squash_inputs(mv, lo, hi, kind, margin)
    d = squash_slopes(mv, lo, hi, kind, margin)
    Ku = d[:, :, None] * K
    ku = mu - np.einsum('tij,tj->ti', Ku, mx)
    Sigma_u = d[:, :, None] * Sigma * d[:, None, :]
    Su = d[:, :, None] * Sv * d[:, None, :]
    return Ku, ku, Sigma_u, mu, Su
