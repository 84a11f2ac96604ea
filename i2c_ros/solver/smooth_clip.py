"""The smooth clip: the identity inside the box's margins, a smooth saturation in them.

docs/method.md, "Input bounds", rule ``smooth``: with the margin ``m = min(f (b - a),
(b - a) / 2)`` (``f`` the option ``smooth_margin``) and the identity interval
``[a + m, b - m]``::

    u = v                                     on  [a + m, b - m]
    u = b - m exp(-(v - (b - m)) / m)         above it
    u = a + m exp((v - (a + m)) / m)          below it

Value and slope are continuous at the joins (slope 1 from both sides), so the map is C1;
it is strictly increasing and maps every ``v`` strictly inside ``(a, b)``. Unlike ``squash``
(``tanh``, slope ``< 1`` everywhere but the centre) an input inside the identity interval
is exactly the one the posterior holds: the plan is not reshaped where the bounds do not
bite. The slope ``exp(-s)`` goes to 0 in saturation, so the controller read out over ``u``
(``K_u = D K_v``, :func:`~i2c_ros.solver.squash.input_space`) has no feedback on a
saturated input, as box-DDP's clamped rows. An input whose bounds are not both finite is
not mapped.
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.numerics.jit import inline

EDGE = 1e-9
"""How close to a bound :func:`smooth_unclip` maps an input on or beyond it (a fraction
of ``m``)."""


@inline
def margin_of(lo: float, hi: float, fraction: float) -> float:
    """``m = min(fraction (hi - lo), (hi - lo) / 2)``."""
    return min(fraction, 0.5) * (hi - lo)


@inline
def smooth_clip(v: float, lo: float, hi: float, fraction: float) -> float:
    """The map of the module docstring; ``v`` itself where a bound is infinite."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return v
    m = margin_of(lo, hi, fraction)
    if v > hi - m:
        return hi - m * math.exp(-(v - (hi - m)) / m)
    if v < lo + m:
        return lo + m * math.exp((v - (lo + m)) / m)
    return v


@inline
def smooth_clip_slope(v: float, lo: float, hi: float, fraction: float) -> float:
    """``du / dv``: 1 on the identity interval, ``exp(-distance / m)`` beyond it."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 1.0
    m = margin_of(lo, hi, fraction)
    if v > hi - m:
        return math.exp(-(v - (hi - m)) / m)
    if v < lo + m:
        return math.exp((v - (lo + m)) / m)
    return 1.0


def _box(lo: np.ndarray, hi: np.ndarray, fraction: float, shape: tuple[int, ...]
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(finite, lo, hi, m)`` broadcast to the input axis, finite stand-ins elsewhere."""
    lo, hi = np.broadcast_to(lo, shape), np.broadcast_to(hi, shape)
    finite = np.isfinite(lo) & np.isfinite(hi)
    a, b = np.where(finite, lo, -1.0), np.where(finite, hi, 1.0)
    return finite, a, b, min(fraction, 0.5) * (b - a)


def smooth_clip_inputs(v: np.ndarray, lo: np.ndarray, hi: np.ndarray, fraction: float
                       ) -> np.ndarray:
    """:func:`smooth_clip` on inputs with leading batch axes (numpy)."""
    v = np.asarray(v, dtype=float)
    finite, a, b, m = _box(lo, hi, fraction, v.shape[-1:])
    upper = b - m * np.exp(-np.maximum(v - (b - m), 0.0) / m)
    lower = a + m * np.exp(np.minimum(v - (a + m), 0.0) / m)
    u = np.where(v > b - m, upper, np.where(v < a + m, lower, v))
    return np.where(finite, u, v)


def smooth_clip_slopes(v: np.ndarray, lo: np.ndarray, hi: np.ndarray, fraction: float
                       ) -> np.ndarray:
    """:func:`smooth_clip_slope` on inputs with leading batch axes (numpy)."""
    v = np.asarray(v, dtype=float)
    finite, a, b, m = _box(lo, hi, fraction, v.shape[-1:])
    d = np.exp(-np.maximum(v - (b - m), 0.0) / m) * np.exp(np.minimum(v - (a + m), 0.0) / m)
    return np.where(finite, d, 1.0)


def smooth_unclip(u: np.ndarray, lo: np.ndarray, hi: np.ndarray, fraction: float
                  ) -> np.ndarray:
    """The ``v`` with ``smooth_clip(v) = u``; an input on or beyond a bound maps to just inside."""
    u = np.asarray(u, dtype=float)
    finite, a, b, m = _box(lo, hi, fraction, u.shape[-1:])
    up = np.maximum(b - u, EDGE * m)
    down = np.maximum(u - a, EDGE * m)
    v = np.where(u > b - m, (b - m) - m * np.log(up / m),
                 np.where(u < a + m, (a + m) + m * np.log(down / m), u))
    return np.where(finite, v, u)
