"""Plant-side execution of the latest policy message (ROS-free).

A controller next to the plant holds the newest decoded :class:`~i2c_ros.wire.policy_message.
PolicyMessage` and, at every plant step, turns the plant's own state and the current time
into a command: the policy's step for that time (the rule of :meth:`i2c_ros.
receding_horizon.Plan.index`, ``round((now - start) / dt)`` clamped to the steps), the
conditional ``u = k_t + K_t x`` of method section 2 and, where the expert controller is
used, the gate of method section 4 (feedback inside the region, the open-loop input mean
``mu_t`` outside), clipped to the input limits. So the command equals the planner's own
:meth:`Plan.act <i2c_ros.planner.receding_horizon.Plan.act>` on the same state and stamp.

Safety rules: no policy, or a stale one (``now - start`` beyond the ``steps dt`` it
covers or beyond ``policy_timeout``), gives zero effort; :meth:`Executor.update` refuses a
policy that starts further than ``future_tolerance`` ahead of the plant's clock (a bad
stamp cannot take control away), one that starts before the held one, one that is stale
on arrival, or one of other dimensions, and keeps the held one. The swap is one reference
assignment and a held policy is immutable, so a plant step that runs concurrently with an
update sees either the old or the new policy.

The per-step path allocates no arrays: one compiled call (:mod:`i2c_ros.execution.policy_step`)
writes into the executor's buffers (the returned ``u`` is overwritten by the next call;
copy it to keep it).
"""
from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np

from i2c_ros.execution.policy_step import INSIDE, NOT_FINITE, policy_step
from i2c_ros.wire.policy_message import PolicyMessage

OK = 'ok'
"""Status: the command comes from the held policy."""

NO_POLICY = 'no_policy'
"""Status: no policy has been accepted yet (zero effort)."""

STALE = 'stale'
"""Status: the held policy is older than its steps or than ``policy_timeout`` (zero effort)."""

NON_FINITE = 'non_finite'
"""Status: the policy gave a non-finite command for this state (zero effort)."""


class Command(NamedTuple):
    """One plant-side command.

    ``u`` (clipped; the executor's buffer), its covariance (``Sigma_t`` inside the gate,
    ``Su_t`` outside, zero without a policy), whether the gate was inside, the policy step
    (``-1`` without one) and a status (:data:`OK`, :data:`NO_POLICY`, :data:`STALE`,
    :data:`NON_FINITE`).
    """

    u: np.ndarray
    cov: np.ndarray
    inside: bool
    step: int
    status: str


class Executor:
    """Holds the latest policy message and computes the plant's command at every step.

    ``nx``, ``nu``: the plant's dimensions (a policy of others is refused).
    ``policy_timeout`` (s, >= 0; ``0`` or ``inf``: none, the steps alone): a policy older
    than this (``now - start``) gives zero effort, as does one past its last step.
    ``future_tolerance`` (s, >= 0): how far a policy's start may lie ahead of ``now``.
    :meth:`update` may run in another thread than :meth:`command`; :meth:`command` has one
    caller (the plant's step), since it writes into the executor's buffers.
    """

    def __init__(self, nx: int, nu: int, policy_timeout: float = 0.5,
                 future_tolerance: float = 0.02) -> None:
        if nx < 1 or nu < 1:
            raise ValueError(f'nx and nu must be >= 1, got {nx}, {nu}')
        self.nx, self.nu = int(nx), int(nu)
        self._timeout_ns = math.inf
        self._policy_timeout = 0.0
        self._future_tolerance = 0.0
        self.policy_timeout = policy_timeout
        self.future_tolerance = future_tolerance
        self._held: _Held | None = None
        self._x = np.zeros(nx)
        self._u = np.zeros(nu)
        self._zero_u = _readonly(np.zeros(nu))
        self._zero_cov = _readonly(np.zeros((nu, nu)))
        self._no_gate = (_readonly(np.zeros((1, nx))), _readonly(np.zeros((1, nx, nx))))
        self._warm_up()

    def _warm_up(self) -> None:
        """Compile (or load) the kernel for read-only policy arrays before the first step."""
        nx, nu = self.nx, self.nu
        K, k = _readonly(np.zeros((1, nu, nx))), _readonly(np.zeros((1, nu)))
        lo, hi = _readonly(np.zeros(nu)), _readonly(np.zeros(nu))
        policy_step(K, k, k, *self._no_gate, 1.0, True, 0, self._x, lo, hi, self._u)

    @property
    def policy(self) -> PolicyMessage | None:
        """The held policy (``None`` before the first accepted one)."""
        held = self._held
        return None if held is None else held.policy

    @property
    def policy_timeout(self) -> float:
        """Seconds after its start stamp that a policy gives zero effort (0: no timeout)."""
        return self._policy_timeout

    @policy_timeout.setter
    def policy_timeout(self, seconds: float) -> None:
        if not float(seconds) >= 0.0:
            raise ValueError(f'policy_timeout must be >= 0 s, got {seconds}')
        self._policy_timeout = float(seconds)
        self._timeout_ns = math.inf if seconds == 0.0 else float(seconds) * 1e9

    @property
    def future_tolerance(self) -> float:
        """Seconds that a policy's start stamp may lie ahead of the plant's clock."""
        return self._future_tolerance

    @future_tolerance.setter
    def future_tolerance(self, seconds: float) -> None:
        if not float(seconds) >= 0.0:
            raise ValueError(f'future_tolerance must be >= 0 s, got {seconds}')
        self._future_tolerance = float(seconds)

    def reason_to_refuse(self, policy: PolicyMessage, now_ns: int) -> str | None:
        """Why :meth:`update` would refuse ``policy`` at ``now_ns``, or ``None``."""
        if (policy.nx, policy.nu) != (self.nx, self.nu):
            return (f'policy for nx = {policy.nx}, nu = {policy.nu}; the plant has '
                    f'nx = {self.nx}, nu = {self.nu}')
        lead = policy.origin_ns - now_ns
        if lead > self.future_tolerance * 1e9:
            return (f'policy starts {lead * 1e-9:.3f} s in the future (tolerance '
                    f'{self.future_tolerance:g} s)')
        held = self._held
        if held is not None and policy.origin_ns < held.origin_ns:
            return (f'policy starts {(held.origin_ns - policy.origin_ns) * 1e-9:.3f} s before '
                    'the one held')
        age = -lead
        if age > policy.span_ns or age > self._timeout_ns:
            return f'policy is stale on arrival ({age * 1e-9:.3f} s old)'
        return None

    def update(self, policy: PolicyMessage, now_ns: int) -> str | None:
        """Hold ``policy`` from now on: ``None``, or the reason it was refused.

        A refused policy leaves the held one in place (:meth:`reason_to_refuse`).
        """
        reason = self.reason_to_refuse(policy, now_ns)
        if reason is None:
            gm, gi = (policy.gate_mean, policy.gate_inv) if policy.expert else self._no_gate
            assert gm is not None and gi is not None
            self._held = _Held(policy, policy.origin_ns, policy.dt_ns, policy.steps,
                               policy.span_ns, _kernel_array(policy.K),
                               _kernel_array(policy.k), _kernel_array(policy.mu),
                               _kernel_array(gm), _kernel_array(gi), float(policy.threshold),
                               bool(policy.expert), _kernel_array(policy.u_min),
                               _kernel_array(policy.u_max), policy.Sigma, policy.Su)
        return reason

    def clear(self) -> None:
        """Drop the held policy (zero effort until the next one)."""
        self._held = None

    def command(self, x: np.ndarray, now_ns: int) -> Command:
        """The command for the plant's state ``x`` (``nx`` numbers) at ``now_ns``."""
        h = self._held
        if h is None:
            return Command(self._zero_u, self._zero_cov, False, -1, NO_POLICY)
        age = now_ns - h.origin_ns
        if age > h.span_ns or age > self._timeout_ns:
            return Command(self._zero_u, self._zero_cov, False, -1, STALE)
        t = int(round(age / h.dt_ns))
        t = 0 if t < 0 else (t if t < h.steps else h.steps - 1)
        if not (type(x) is np.ndarray and x.dtype == _F64 and x.flags.c_contiguous
                and x.flags.writeable and x.shape == self._x.shape):
            self._x[:] = x  # the kernel's one argument type, without a copy where it is
            x = self._x
        u = self._u
        code = policy_step(h.K, h.k, h.mu, h.gate_mean, h.gate_inv, h.threshold, h.expert, t,
                           x, h.u_min, h.u_max, u)
        if code == NOT_FINITE:
            return Command(self._zero_u, self._zero_cov, False, -1, NON_FINITE)
        inside = code == INSIDE
        return Command(u, h.Sigma[t] if inside else h.Su[t], inside, t, OK)


class _Held(NamedTuple):
    """A held policy with its arrays unpacked for the per-step call (swapped as one)."""

    policy: PolicyMessage
    origin_ns: int
    dt_ns: int
    steps: int
    span_ns: int
    K: np.ndarray
    k: np.ndarray
    mu: np.ndarray
    gate_mean: np.ndarray
    gate_inv: np.ndarray
    threshold: float
    expert: bool
    u_min: np.ndarray
    u_max: np.ndarray
    Sigma: np.ndarray
    Su: np.ndarray


_F64 = np.dtype(np.float64)


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _kernel_array(a: np.ndarray) -> np.ndarray:
    """``a`` as the kernel's one argument type: read-only C-contiguous float64.

    Copied only when it is not (a decoded message's arrays are), so that the kernel is
    never compiled a second time for another array type during a run.
    """
    if a.dtype == np.float64 and a.flags.c_contiguous and not a.flags.writeable:
        return a
    return _readonly(np.array(a, dtype=np.float64, order='C'))


def step_cost_us(executor: Executor, x: np.ndarray, now_ns: int, repeats: int = 20000
                 ) -> float:
    """Median over 5 rounds of the mean microseconds per :meth:`Executor.command` call."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    rounds = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats):
            executor.command(x, now_ns)
        rounds.append((time.perf_counter() - start) / repeats * 1e6)
    return float(np.median(rounds))


__all__ = ['Command', 'Executor', 'NON_FINITE', 'NO_POLICY', 'OK', 'STALE', 'step_cost_us']
