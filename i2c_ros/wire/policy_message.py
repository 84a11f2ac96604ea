"""The ``policy`` wire format: a replan's time-indexed policy as one labelled float64 array.

ROS-free. After every replan the planner sends the policy of method section 2
("Controller") with the expert gate of method section 4, so that a controller next to the
plant applies it at its own rate (:mod:`i2c_ros.execution.executor`). The format is one
``std_msgs/Float64MultiArray``; :func:`encode` gives its plain data (the ``layout.dim``
list of label/size/stride, ``layout.data_offset`` and the flat float64 ``data``), so the
node only copies it into a message, and :func:`decode` reads it back from any object with
those fields (an rclpy message, a bag's decoded message, or :class:`Encoded`).

``data[0:data_offset]`` is the header (``data_offset = 10 + 2 nu``)::

    0 format version (1 or 2)   1 stamp sec   2 stamp nanosec   3 dt (ns)   4 steps H
    5 nx   6 nu   7 expert (0/1)   8 per_trajectory (0/1)   9 gate threshold
    10.. u_min (nu)   10+nu.. u_max (nu)

followed by an ``H x R`` row-major matrix, one row per step ``t`` (stamp ``start + t dt``):
``dim[0] = ('step', H, H R)``, ``dim[1] = (row schema, R, R)``. A row holds, in this order,
``k (nu)``, ``K (nu x nx)``, ``mx (nx)``, ``Sigma (nu x nu)``, ``mu (nu)``, ``Su (nu x nu)``
and, only where the expert gate is used, ``gate_mean (nx)`` and ``gate_inv (nx x nx)``;
matrices row major. The schema label spells it, e.g. ``k:1,K:1x4,mx:4,Sigma:1x1,mu:1,
Su:1x1,gate_mean:4,gate_inv:4x4``. ``docs/policy.md`` documents it for other languages.

The version says how the rows travel (:data:`DTYPES`): version 1 as float64 values, one
per slot of ``data``; version 2 as float32 values (half the bytes), two per float64 slot:
slot ``i`` is the float64 whose little-endian bytes are those of float32 values ``2i`` and
``2i + 1`` in little-endian order (a zero float32 after an odd count), so on a
little-endian host the slots' memory read as float32 is the row matrix; the dimensions
count float32 values. The header stays float64 in both, so stamps, sizes and limits are
exact. Every packed float32 is finite, hence so is every slot's float64 (its sign and
exponent bits are those of a finite float32): readers and recorders that copy ``data``
keep the bits.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from i2c_ros.solver.policy import Policy
from i2c_ros.wire.decode import MessageError

VERSION = 1
"""The format version in ``data[0]`` of float64 rows (the first one)."""

VERSION_FLOAT32 = 2
"""The format version in ``data[0]`` of rows packed as float32, two per float64 slot."""

DTYPES = {VERSION: 'float64', VERSION_FLOAT32: 'float32'}
"""How the rows travel, by format version; a decoder refuses any other version."""

VERSIONS = {dtype: version for version, dtype in DTYPES.items()}
"""The format version of each row dtype (``'float64'``, ``'float32'``)."""

HEADER = 10
"""Header length before the input limits: ``data_offset = HEADER + 2 nu``."""

STEP_LABEL = 'step'
"""Label of ``dim[0]``, the time steps."""

MAX_DIMENSION = 1000
"""Largest ``nx`` or ``nu`` a decoder accepts (a guard against garbled sizes)."""

MAX_STEPS = 1_000_000
"""Largest number of steps a decoder accepts."""

MAX_SEC = 2 ** 31 - 1
"""Largest start stamp second (``builtin_interfaces/Time.sec`` is an int32)."""

_NS = 1_000_000_000


class PolicyMessageError(MessageError):
    """A policy message that cannot be decoded (the text is the one reason)."""


class Dimension(NamedTuple):
    """One ``std_msgs/MultiArrayDimension``: ``label``, ``size``, ``stride``."""

    label: str
    size: int
    stride: int


class Encoded(NamedTuple):
    """The plain data of a ``std_msgs/Float64MultiArray``.

    ``layout.dim``, ``layout.data_offset`` and ``data`` (float64, C contiguous).
    """

    dim: tuple[Dimension, ...]
    data_offset: int
    data: np.ndarray


@dataclass(frozen=True, eq=False)
class PolicyMessage:
    """The content of one policy message (method sections 2 and 4), arrays read-only.

    Step ``t`` (``0 <= t < steps``) stands for the stamp ``origin_ns + t dt_ns``: command
    ``k_t + K_t x`` with covariance ``Sigma_t``; with ``expert``, only where
    ``(x - gate_mean_t)' gate_inv_t (x - gate_mean_t) <= threshold``, else the open-loop
    input ``mu_t`` with covariance ``Su_t``; clipped to ``[u_min, u_max]``. ``mx_t`` is
    the nominal (posterior mean) state. ``per_trajectory`` records that ``threshold`` is
    the per-step quantile of a trajectory-level probability (it is already per step).
    ``dtype`` is how the rows travel (:data:`VERSIONS`); with ``'float32'`` the arrays
    hold float32 values (as float64), so an encoded message decodes to an equal one.
    """

    origin_ns: int
    dt_ns: int
    k: np.ndarray
    K: np.ndarray
    mx: np.ndarray
    Sigma: np.ndarray
    mu: np.ndarray
    Su: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    expert: bool = False
    threshold: float = math.inf
    per_trajectory: bool = False
    gate_mean: np.ndarray | None = None
    gate_inv: np.ndarray | None = None
    dtype: str = 'float64'

    @property
    def steps(self) -> int:
        """Number of steps ``H`` the message covers."""
        return int(self.k.shape[0])

    @property
    def nx(self) -> int:
        """State dimension."""
        return int(self.K.shape[2])

    @property
    def nu(self) -> int:
        """Input dimension."""
        return int(self.K.shape[1])

    @property
    def span_ns(self) -> int:
        """Nanoseconds from the start stamp after which the policy is stale (``H dt``)."""
        return self.steps * self.dt_ns

    def arrays(self) -> dict[str, np.ndarray]:
        """The per-step arrays in wire order (the gate's only where ``expert``)."""
        out = {'k': self.k, 'K': self.K, 'mx': self.mx, 'Sigma': self.Sigma,
               'mu': self.mu, 'Su': self.Su}
        if self.expert:
            assert self.gate_mean is not None and self.gate_inv is not None
            out['gate_mean'] = self.gate_mean
            out['gate_inv'] = self.gate_inv
        return out

    def equals(self, other: PolicyMessage) -> bool:
        """Exact equality of every field (arrays bit for bit in value, NaN-free)."""
        scalars = ('origin_ns', 'dt_ns', 'expert', 'threshold', 'per_trajectory', 'dtype')
        if any(getattr(self, n) != getattr(other, n) for n in scalars):
            return False
        mine, theirs = self.arrays(), other.arrays()
        mine.update(u_min=self.u_min, u_max=self.u_max)
        theirs.update(u_min=other.u_min, u_max=other.u_max)
        return mine.keys() == theirs.keys() and all(
            a.dtype == theirs[n].dtype and np.array_equal(a, theirs[n]) for n, a in mine.items())

    @classmethod
    def of_policy(cls, pol: Policy, origin_ns: int, dt_ns: int, steps: int = 0,
                  dtype: str = 'float64') -> PolicyMessage:
        """The message of ``pol`` whose step 0 stands for ``origin_ns``, steps ``dt_ns`` apart.

        Its first ``steps`` steps (0: all), the per-step arrays rounded to ``dtype``
        (:data:`VERSIONS`; the limits stay float64). The gate is the one
        :meth:`Policy.inside <i2c_ros.solver.policy.Policy.inside>` uses: ``gate_mean`` else
        ``mx``, ``gate_inv`` else ``Sx_inv`` else ``Sx^-1``. Raises ``ValueError`` for a
        negative ``steps``, an unknown ``dtype`` or a value beyond its range.
        """
        if steps < 0:
            raise ValueError(f'steps must be >= 0, got {steps}')
        if dtype not in VERSIONS:
            raise ValueError(f'policy dtype {dtype!r}; choose one of {sorted(VERSIONS)}')
        n = pol.horizon if steps == 0 else min(steps, pol.horizon)
        gate_mean = gate_inv = None
        if pol.expert:
            gate_mean = pol.mx if pol.gate_mean is None else pol.gate_mean
            gate_inv = pol.gate_inv if pol.gate_inv is not None else pol.Sx_inv
            if gate_inv is None:
                gate_inv = np.linalg.inv(pol.Sx)
            gate_mean, gate_inv = _rounded(gate_mean[:n], dtype), _rounded(gate_inv[:n], dtype)
        return cls(origin_ns=int(origin_ns), dt_ns=int(dt_ns),
                   k=_rounded(pol.k[:n], dtype), K=_rounded(pol.K[:n], dtype),
                   mx=_rounded(pol.mx[:n], dtype), Sigma=_rounded(pol.Sigma[:n], dtype),
                   mu=_rounded(pol.mu[:n], dtype), Su=_rounded(pol.Su[:n], dtype),
                   u_min=_frozen(pol.u_min), u_max=_frozen(pol.u_max),
                   expert=bool(pol.expert),
                   threshold=float(pol.threshold) if pol.expert else math.inf,
                   per_trajectory=bool(pol.per_trajectory), gate_mean=gate_mean,
                   gate_inv=gate_inv, dtype=dtype)


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=np.float64, order='C')
    out.flags.writeable = False
    return out


def _rounded(a: np.ndarray, dtype: str) -> np.ndarray:
    """``a`` as float64 holding ``dtype`` values (read-only); ``ValueError`` on overflow."""
    if dtype == 'float64':
        return _frozen(a)
    return _frozen(_as_float32(np.asarray(a, dtype=np.float64)))


def _as_float32(a: np.ndarray) -> np.ndarray:
    """``a`` rounded to float32; ``ValueError`` where a finite value exceeds its range."""
    with np.errstate(over='ignore'):
        out = a.astype(np.float32)
    if not np.isfinite(out).all() and np.isfinite(a).all():
        raise ValueError(f'a policy value of magnitude {float(np.abs(a).max()):.3g} exceeds '
                         'the float32 range; send this policy as float64')
    return out


def packed_slots(values: int, dtype: str) -> int:
    """The float64 slots of ``data`` that ``values`` row values of ``dtype`` take."""
    return values if dtype == 'float64' else (values + 1) // 2


def row_fields(nx: int, nu: int, expert: bool) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """The fields of one row in wire order, with their per-step shapes."""
    fields: tuple[tuple[str, tuple[int, ...]], ...] = (
        ('k', (nu,)), ('K', (nu, nx)), ('mx', (nx,)), ('Sigma', (nu, nu)), ('mu', (nu,)),
        ('Su', (nu, nu)))
    if expert:
        fields += (('gate_mean', (nx,)), ('gate_inv', (nx, nx)))
    return fields


def row_schema(nx: int, nu: int, expert: bool) -> str:
    """The label of ``dim[1]``, e.g. ``k:1,K:1x4,mx:4,...`` (name:shape, wire order)."""
    return ','.join(f'{name}:{"x".join(map(str, shape))}'
                    for name, shape in row_fields(nx, nu, expert))


def encode(m: PolicyMessage) -> Encoded:
    """The ``Float64MultiArray`` data of a message.

    The result is ``msg.layout.dim``, ``msg.layout.data_offset`` and ``msg.data``. Raises
    ``ValueError`` for a message the format cannot hold: a start stamp that is not a ROS
    time, a ``dt`` that is not positive (or not exact in float64), inconsistent shapes, no
    steps, an unknown ``dtype``, a value beyond the float32 range with ``'float32'``.
    """
    nx, nu, H = m.nx, m.nu, m.steps
    if not (0 <= m.origin_ns <= MAX_SEC * _NS + _NS - 1 and 0 < m.dt_ns < 2 ** 53):
        raise ValueError(f'start stamp {m.origin_ns} ns and dt {m.dt_ns} ns: the stamp must '
                         'be a ROS time (sec in [0, 2^31)) and dt positive, below 2^53 ns')
    fields = m.arrays()
    layout = row_fields(nx, nu, m.expert)
    for name, shape in layout:
        if fields[name].shape != (H, *shape):
            raise ValueError(f'{name} has shape {fields[name].shape}; expected {(H, *shape)}')
    if H < 1 or m.u_min.shape != (nu,) or m.u_max.shape != (nu,):
        raise ValueError(f'a policy message needs at least one step and limits of {nu} '
                         'values')
    if m.dtype not in VERSIONS:
        raise ValueError(f'policy dtype {m.dtype!r}; choose one of {sorted(VERSIONS)}')
    width = sum(math.prod(shape) for _, shape in layout)
    offset = HEADER + 2 * nu
    data = np.empty(offset + packed_slots(H * width, m.dtype))
    data[:HEADER] = (VERSIONS[m.dtype], m.origin_ns // _NS, m.origin_ns % _NS, m.dt_ns, H,
                     nx, nu, float(m.expert), float(m.per_trajectory), m.threshold)
    data[HEADER:HEADER + nu] = m.u_min
    data[HEADER + nu:offset] = m.u_max
    rows = np.empty((H, width))
    col = 0
    for a in fields.values():
        n = a[0].size
        rows[:, col:col + n] = a.reshape(H, n)
        col += n
    data[offset:] = _packed(rows.reshape(-1), m.dtype)
    dim = (Dimension(STEP_LABEL, H, H * width), Dimension(row_schema(nx, nu, m.expert), width,
                                                          width))
    return Encoded(dim, offset, data)


def _packed(values: np.ndarray, dtype: str) -> np.ndarray:
    """The slots of ``values``: themselves (float64), or float32 pairs in each slot's bytes."""
    if dtype == 'float64':
        return values
    pairs = np.zeros(2 * packed_slots(values.size, dtype), dtype='<f4')
    pairs[:values.size] = _as_float32(values)
    return pairs.view('<f8')


def _unpacked(slots: np.ndarray, values: int, dtype: str) -> np.ndarray:
    """The ``values`` row values (float64) that ``slots`` carry as ``dtype``."""
    if dtype == 'float64':
        return slots
    return np.ascontiguousarray(slots, dtype='<f8').view('<f4')[:values].astype(np.float64)


def _integer(value: float, name: str, low: int, high: int) -> int:
    value = float(value)
    if not (math.isfinite(value) and value == int(value) and low <= value <= high):
        raise PolicyMessageError(f'header field {name} is {value!r}; it must be an integer '
                                 f'in [{low}, {high}]')
    return int(value)


def _flag(value: float, name: str) -> bool:
    value = float(value)
    if value not in (0.0, 1.0):
        raise PolicyMessageError(f'header field {name} is {value!r}; it must be 0 or 1')
    return value == 1.0


def decode(dim: Sequence[Any], data_offset: int, data: Any) -> PolicyMessage:
    """The :class:`PolicyMessage` of a ``Float64MultiArray``'s fields.

    ``dim`` is a sequence of objects with ``label``, ``size`` and ``stride`` (ROS
    ``MultiArrayDimension`` or :class:`Dimension`), ``data`` any float sequence (``array``,
    list, numpy). A message that is truncated, padded, of another version, with sizes,
    labels or strides that disagree with its header, non-finite values (only
    ``u_min``/``u_max`` may be infinite and ``threshold`` ``+inf``), inverted limits or
    negative variances raises :class:`PolicyMessageError` with one reason.
    """
    try:
        return _decode(dim, data_offset, data)
    except PolicyMessageError:
        raise
    except (TypeError, ValueError, AttributeError, IndexError, OverflowError) as err:
        raise PolicyMessageError(f'malformed policy message ({type(err).__name__}: {err})'
                                 ) from err


def decode_msg(msg: Any) -> PolicyMessage:
    """:func:`decode` of a message object (``msg.layout.dim``, ``.data_offset``, ``.data``)."""
    try:
        layout = msg.layout
        dim, offset, data = layout.dim, layout.data_offset, msg.data
    except AttributeError as err:
        raise PolicyMessageError(f'not a Float64MultiArray ({err})') from err
    return decode(dim, offset, data)


def _decode(dim: Sequence[Any], data_offset: int, data: Any) -> PolicyMessage:
    if data is None:
        raise PolicyMessageError('policy message has no data')
    flat = np.array(data, dtype=np.float64).reshape(-1)
    if flat.size < HEADER:
        raise PolicyMessageError(f'policy message has {flat.size} values, fewer than its '
                                 f'{HEADER}-value header')
    head = flat[:HEADER]
    version = float(head[0])
    if version not in DTYPES:
        raise PolicyMessageError(f'policy format version {version!r}; this decoder reads '
                                 f'{" and ".join(map(str, sorted(DTYPES)))}')
    dtype = DTYPES[int(version)]
    sec = _integer(head[1], 'stamp sec', 0, MAX_SEC)
    nanosec = _integer(head[2], 'stamp nanosec', 0, _NS - 1)
    dt_ns = _integer(head[3], 'dt', 1, 2 ** 53)
    H = _integer(head[4], 'steps', 1, MAX_STEPS)
    nx = _integer(head[5], 'nx', 1, MAX_DIMENSION)
    nu = _integer(head[6], 'nu', 1, MAX_DIMENSION)
    expert = _flag(head[7], 'expert')
    per_trajectory = _flag(head[8], 'per_trajectory')
    threshold = float(head[9])
    if not threshold > 0.0:
        raise PolicyMessageError(f'gate threshold is {threshold!r}; it must be positive')
    offset = HEADER + 2 * nu
    if int(data_offset) != offset:
        raise PolicyMessageError(f'data_offset is {data_offset}; the header of nu = {nu} '
                                 f'takes {offset}')
    fields = row_fields(nx, nu, expert)
    width = sum(math.prod(shape) for _, shape in fields)
    expected = (Dimension(STEP_LABEL, H, H * width),
                Dimension(row_schema(nx, nu, expert), width, width))
    got = tuple(Dimension(str(d.label), int(d.size), int(d.stride)) for d in dim)
    if len(got) != len(expected):
        raise PolicyMessageError(f'layout has {len(got)} dimensions; the policy format has '
                                 f'{len(expected)} (step, row)')
    for i, (a, b) in enumerate(zip(got, expected)):
        if a != b:
            raise PolicyMessageError(f'layout dim[{i}] is {tuple(a)}; the header needs '
                                     f'{tuple(b)}')
    needed = offset + packed_slots(H * width, dtype)
    if flat.size != needed:
        raise PolicyMessageError(f'policy message has {flat.size} values; its layout needs '
                                 f'{needed} ({dtype} rows)')
    u_min, u_max = flat[HEADER:HEADER + nu], flat[HEADER + nu:offset]
    if np.isnan(u_min).any() or np.isnan(u_max).any() or (u_min > u_max).any():
        raise PolicyMessageError(f'input limits [{u_min.tolist()}, {u_max.tolist()}] are '
                                 'not ordered numbers')
    rows = _unpacked(flat[offset:], H * width, dtype).reshape(H, width)
    if not np.isfinite(rows).all():
        bad = int(np.argmax(~np.isfinite(rows).all(axis=1)))
        raise PolicyMessageError(f'policy step {bad} holds non-finite values')
    arrays: dict[str, np.ndarray] = {}
    col = 0
    for name, shape in fields:
        n = math.prod(shape)
        arrays[name] = _frozen(rows[:, col:col + n].reshape((H, *shape)))
        col += n
    for name in ('Sigma', 'Su', 'gate_inv'):
        if name in arrays and (np.diagonal(arrays[name], axis1=1, axis2=2) < 0.0).any():
            raise PolicyMessageError(f'{name} has a negative diagonal entry')
    return PolicyMessage(origin_ns=sec * _NS + nanosec, dt_ns=dt_ns, u_min=_frozen(u_min),
                         u_max=_frozen(u_max), expert=expert, threshold=threshold,
                         per_trajectory=per_trajectory, dtype=dtype, **arrays)


__all__ = ['DTYPES', 'Dimension', 'Encoded', 'HEADER', 'PolicyMessage', 'PolicyMessageError',
           'VERSION', 'VERSIONS', 'VERSION_FLOAT32', 'decode', 'decode_msg', 'encode',
           'packed_slots', 'row_fields', 'row_schema']
