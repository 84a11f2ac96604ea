"""The compiled-model contract: the functions the compiled E-step calls (method section 7).

A :class:`CompiledModel` is a task's dynamics and features as numba functions plus a
parameter vector. The E-step receives them as first-class functions of fixed signatures,
so it is compiled (and cached) once for every model, and a model is added without
touching solver code::

    dynamics(p, x, u, out)           # out[b] = f(x[b], u[b]), inputs clipped inside
    features(p, x, out)              # out[b] = phi(x[b])      (running state features)
    terminal_features(p, x, out)     # out[b] = phi_T(x[b])

and, optionally, the exact Jacobians at one point for the linearisation rule (method
section 3), which otherwise takes central differences of ``dynamics`` and ``features``
over its stencil::

    dynamics_jacobian(p, z, y, J)    # z = [x; u]: y = f(x, u), J = df/dz   (nx, nx + nu)
    features_jacobian(p, x, y, J)    # y = phi(x), J = dphi/dx               (nphi, nx)

``p`` is a C-contiguous float64 vector, ``x (B, nx)``, ``u (B, nu)``, ``out``, ``z``,
``y`` and ``J`` are float64 arrays of any layout (the E-step passes views of its
buffers), and each function returns nothing. They must not allocate in the loop nor
raise: numba compiles them with the caller's options (:func:`i2c_ros.numerics.jit.leaf` is the
built-ins' decorator), and a number that cannot be computed is written as NaN, which the
solver's finiteness check reports. Everything a function captures as a global is frozen
into its machine code at compilation; values that change between tasks belong in ``p``.

:func:`batch_dynamics` and :func:`batch_features` turn a compiled model into the numpy
functions of a :class:`~i2c_ros.tasks.task.Task` (leading batch axes), so that a model is
written once.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import types

from i2c_ros.numerics.jit import leaf

Array = np.ndarray
_VECTOR = types.Array(types.float64, 1, 'C')
_BATCH = types.Array(types.float64, 2, 'A')
_POINT = types.Array(types.float64, 1, 'A')
DYNAMICS_TYPE = types.FunctionType(types.void(_VECTOR, _BATCH, _BATCH, _BATCH))
FEATURES_TYPE = types.FunctionType(types.void(_VECTOR, _BATCH, _BATCH))
JACOBIAN_TYPE = types.FunctionType(types.void(_VECTOR, _POINT, _POINT, _BATCH))
FUNCTION_TYPES = (DYNAMICS_TYPE, FEATURES_TYPE, FEATURES_TYPE, JACOBIAN_TYPE, JACOBIAN_TYPE)


@leaf
def no_jacobian(p: Array, z: Array, y: Array, J: Array) -> None:
    """The stand-in of a Jacobian a model does not give (never called: NaN if it were)."""
    for i in range(y.shape[0]):
        y[i] = np.nan
        for j in range(J.shape[1]):
            J[i, j] = np.nan


@dataclass(frozen=True)
class CompiledModel:
    """A model's compiled dynamics and features (the contract above) and their parameters."""

    dynamics: Any
    features: Any
    terminal_features: Any
    params: Array
    dynamics_jacobian: Any = None
    features_jacobian: Any = None

    def __post_init__(self) -> None:
        object.__setattr__(self, 'params',
                           np.ascontiguousarray(np.asarray(self.params, dtype=float).ravel()))
        if (self.dynamics_jacobian is None) != (self.features_jacobian is None):
            raise ValueError('give both dynamics_jacobian and features_jacobian, or neither')

    @property
    def jacobians(self) -> bool:
        """Whether the model gives its exact Jacobians (else the stencil's differences)."""
        return self.dynamics_jacobian is not None

    @property
    def functions(self) -> tuple[Any, Any, Any, Any, Any]:
        """The E-step's function arguments (of ``FUNCTION_TYPES``; ``no_jacobian`` if absent)."""
        return (self.dynamics, self.features, self.terminal_features,
                self.dynamics_jacobian or no_jacobian, self.features_jacobian or no_jacobian)

    @property
    def arguments(self) -> tuple[Any, ...]:
        """The leading arguments of a compiled pass: the functions, ``params``, ``jacobians``."""
        return (*self.functions, self.params, self.jacobians)


def batch_dynamics(model: CompiledModel, nx: int) -> Callable[[Array, Array], Array]:
    """``f(x, u)`` on arrays with leading batch axes, from the compiled model."""
    def step(x: Array, u: Array) -> Array:
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        xb = np.ascontiguousarray(np.broadcast_to(x, lead + x.shape[-1:]).reshape(-1, nx))
        ub = np.ascontiguousarray(np.broadcast_to(u, lead + u.shape[-1:]).reshape(
            xb.shape[0], -1))
        out = np.empty_like(xb)
        model.dynamics(model.params, xb, ub, out)
        return out.reshape(lead + (nx,))

    return step


def batch_features(model: CompiledModel, size: int, terminal: bool = False
                   ) -> Callable[[Array], Array]:
    """``phi(x)`` (or ``phi_T`` when ``terminal``) on arrays with leading batch axes."""
    function = model.terminal_features if terminal else model.features

    def phi(x: Array) -> Array:
        x = np.asarray(x, dtype=float)
        xb = np.ascontiguousarray(x.reshape(-1, x.shape[-1]))
        out = np.empty((xb.shape[0], size))
        function(model.params, xb, out)
        return out.reshape(x.shape[:-1] + (size,))

    return phi
