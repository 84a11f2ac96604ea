"""The policy wire format (docs/policy.md): exact round trips, the documented layout, refusals."""
import math
from array import array
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from i2c_ros.planner.receding_horizon import Plan
from i2c_ros.wire.policy_message import (
    HEADER,
    VERSION_FLOAT32,
    Dimension,
    PolicyMessage,
    PolicyMessageError,
    decode,
    decode_msg,
    encode,
)

ORIGIN = 1_700_000_123 * 1_000_000_000 + 987_654_321  # a wall-clock stamp, beyond 2^53 ns


def _plan(solutions, name, gate):
    """``gate``: 'induced' (the solver's execution gate), 'posterior' (the paper's: ``mx``,
    ``Sx^-1``) or 'none' (linear execution)."""
    task, sol = solutions[name]
    policy = sol.policy
    if gate == 'posterior':
        policy = replace(policy, gate_mean=None, gate_inv=None)
    policy = policy.gated(gate != 'none', 0.95)
    return Plan(sol, policy, ORIGIN, int(round(task.dt * 1e9)))


CASES = [(name, gate) for name in ('pendulum', 'cartpole')
         for gate in ('induced', 'posterior', 'none')]


def _as_ros(enc):
    """A stand-in of the rclpy message the node fills (``array('d')`` data, dim objects)."""
    dims = [SimpleNamespace(label=d.label, size=d.size, stride=d.stride) for d in enc.dim]
    return SimpleNamespace(layout=SimpleNamespace(dim=dims, data_offset=enc.data_offset),
                           data=array('d', enc.data.tobytes()))


@pytest.mark.parametrize('name,gate', CASES)
def test_the_policy_round_trips_exactly(solutions, name, gate):
    plan = _plan(solutions, name, gate)
    original = plan.message()
    enc = encode(plan.message())
    for back in (decode(enc.dim, enc.data_offset, enc.data), decode_msg(_as_ros(enc)),
                 decode(list(enc.dim), enc.data_offset, enc.data.tolist())):
        assert back.equals(original)
        assert back.origin_ns == ORIGIN and back.dt_ns == plan.dt_ns
        for field in ('K', 'k', 'mx', 'Sigma', 'mu', 'Su', 'u_min', 'u_max'):
            assert np.array_equal(getattr(back, field), getattr(original, field)), field
            assert not getattr(back, field).flags.writeable
    assert original.expert == (gate != 'none')
    pol = plan.policy
    assert np.array_equal(original.K, pol.K) and np.array_equal(original.mu, pol.mu)
    if gate == 'induced':
        assert np.array_equal(original.gate_mean, pol.gate_mean)
        assert np.array_equal(original.gate_inv, pol.gate_inv)
        assert original.threshold == pol.threshold and original.per_trajectory
    elif gate == 'posterior':
        assert np.array_equal(original.gate_mean, pol.mx)
        assert np.array_equal(original.gate_inv, pol.Sx_inv)
    else:
        assert original.gate_mean is None and original.threshold == math.inf


def test_the_layout_is_the_documented_one(solutions):
    """Read a message by the indices of docs/policy.md alone, without the decoder."""
    plan = _plan(solutions, 'cartpole', 'induced')
    enc = encode(plan.message())
    pol = plan.policy
    H, nu, nx = pol.horizon, 1, 4
    R = nu + nu * nx + nx + nu * nu + nu + nu * nu + nx + nx * nx
    assert enc.data_offset == HEADER + 2 * nu
    assert enc.dim == (Dimension('step', H, H * R),
                       Dimension('k:1,K:1x4,mx:4,Sigma:1x1,mu:1,Su:1x1,gate_mean:4,gate_inv:4x4',
                                 R, R))
    d = enc.data
    assert d.dtype == np.float64 and d.size == enc.data_offset + H * R
    assert d[0] == 1 and int(d[1]) * 10 ** 9 + int(d[2]) == ORIGIN
    assert (d[3], d[4], d[5], d[6], d[7], d[8]) == (4e6, H, nx, nu, 1.0, 1.0)
    assert d[9] == pol.threshold and d[10] == -5.0 and d[11] == 5.0
    t = 37
    row = d[enc.data_offset + t * R:enc.data_offset + (t + 1) * R]
    assert row[0] == pol.k[t, 0]
    assert list(row[1:5]) == list(pol.K[t, 0])
    assert list(row[5:9]) == list(pol.mx[t])
    assert (row[9], row[10], row[11]) == (pol.Sigma[t, 0, 0], pol.mu[t, 0], pol.Su[t, 0, 0])
    assert list(row[12:16]) == list(pol.gate_mean[t])
    assert list(row[16:32]) == list(pol.gate_inv[t].ravel())


def test_a_message_may_carry_the_first_steps_only(solutions):
    plan = _plan(solutions, 'pendulum', 'induced')
    back = decode(*encode(plan.message(12)))
    assert back.steps == 12 and back.span_ns == 12 * plan.dt_ns
    assert np.array_equal(back.K, plan.policy.K[:12])
    assert np.array_equal(back.gate_inv, plan.policy.gate_inv[:12])
    assert decode(*encode(plan.message(10_000))).steps == plan.policy.horizon


def test_the_encoder_refuses_what_the_format_cannot_hold(solutions):
    plan = _plan(solutions, 'pendulum', 'none')
    with pytest.raises(ValueError, match='no time origin'):
        replace(plan, origin_ns=None).message()
    with pytest.raises(ValueError, match='ROS time'):
        encode(replace(plan, origin_ns=-1).message())
    m = plan.message()
    with pytest.raises(ValueError, match='shape'):
        encode(replace(m, mx=m.mx[:, :1]))


def test_limits_may_be_infinite_and_stamps_are_exact():
    H, nx, nu = 3, 2, 2
    m = PolicyMessage(origin_ns=(2 ** 31 - 1) * 10 ** 9 + 999_999_999, dt_ns=1,
                      k=np.zeros((H, nu)), K=np.ones((H, nu, nx)), mx=np.zeros((H, nx)),
                      Sigma=np.ones((H, nu, nu)), mu=np.zeros((H, nu)), Su=np.ones((H, nu, nu)),
                      u_min=np.array([-np.inf, -1.0]), u_max=np.array([np.inf, 1.0]))
    back = decode(*encode(m))
    assert back.equals(m) and back.origin_ns == m.origin_ns
    assert back.u_min[0] == -np.inf and back.u_max[0] == np.inf


def _garble(enc, what):
    dim, offset, data = list(enc.dim), enc.data_offset, enc.data.copy()
    R = dim[1].size
    if what == 'truncated':
        data = data[:-1]
    elif what == 'one value too many':
        data = np.append(data, 0.0)
    elif what == 'header only':
        data = data[:5]
    elif what == 'empty':
        data, dim = np.zeros(0), []
    elif what == 'NaN gain':
        data[offset + 3 * R + 2] = np.nan
    elif what == 'inf feed-forward':
        data[offset] = np.inf
    elif what == 'NaN threshold':
        data[9] = np.nan
    elif what == 'version 3':
        data[0] = 3.0
    elif what == 'fractional nx':
        data[5] = 2.5
    elif what == 'nanosec out of range':
        data[2] = 1e9
    elif what == 'inverted limits':
        data[HEADER], data[HEADER + 1] = 1.0, -1.0
    elif what == 'expert flag 0.5':
        data[7] = 0.5
    elif what == 'negative variance':
        data[offset + 2 * R + 7] = -1.0
    elif what == 'wrong label':
        dim[1] = Dimension('k:1,K:1x2', dim[1].size, dim[1].stride)
    elif what == 'wrong stride':
        dim[0] = Dimension(dim[0].label, dim[0].size, dim[0].stride + 1)
    elif what == 'wrong data_offset':
        offset += 1
    elif what == 'one dimension':
        dim = dim[:1]
    elif what == 'garbled dimension':
        dim[0] = SimpleNamespace(label='step', size='many', stride=None)
    elif what == 'dimension without fields':
        dim[0] = 7
    elif what == 'text data':
        data = ['a'] * data.size
    elif what == 'no data':
        data = None
    return dim, offset, data


GARBLES = ['truncated', 'one value too many', 'header only', 'empty', 'NaN gain',
           'inf feed-forward', 'NaN threshold', 'version 3', 'fractional nx',
           'nanosec out of range', 'inverted limits', 'expert flag 0.5', 'negative variance',
           'wrong label', 'wrong stride', 'wrong data_offset', 'one dimension',
           'garbled dimension', 'dimension without fields', 'text data', 'no data']


@pytest.mark.parametrize('what', GARBLES)
def test_a_bad_message_is_refused_with_one_reason(solutions, what):
    enc = encode(_plan(solutions, 'pendulum', 'induced').message())
    with pytest.raises(PolicyMessageError) as info:
        decode(*_garble(enc, what))
    reason = str(info.value)
    assert reason and '\n' not in reason and len(reason) < 2000, reason
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize('what,words', [('NaN gain', 'step 3 holds non-finite'),
                                        ('truncated', 'values; its layout needs'),
                                        ('version 3', 'version 3.0; this decoder reads 1 and 2'),
                                        ('wrong label', r'layout dim\[1\] is'),
                                        ('inverted limits', 'input limits'),
                                        ('negative variance', 'Su has a negative')])
def test_the_reason_names_the_fault(solutions, what, words):
    enc = encode(_plan(solutions, 'pendulum', 'induced').message())
    with pytest.raises(PolicyMessageError, match=words):
        decode(*_garble(enc, what))


def test_decode_msg_refuses_an_object_that_is_no_multiarray():
    with pytest.raises(PolicyMessageError, match='not a Float64MultiArray'):
        decode_msg(SimpleNamespace(data=[1.0]))


@pytest.mark.parametrize('name,gate', CASES)
def test_float32_rows_round_trip_within_float32_rounding(solutions, name, gate):
    plan = _plan(solutions, name, gate)
    exact = plan.message()
    compact = plan.message(dtype='float32')
    enc = encode(compact)
    assert enc.data[0] == VERSION_FLOAT32 and enc.data.dtype == np.float64
    slots = enc.data[enc.data_offset:]  # each a finite float64: copies keep its bits
    assert np.isfinite(slots).all()
    back = decode_msg(_as_ros(enc))
    assert back.dtype == 'float32' and back.equals(compact) and not back.equals(exact)
    for field, value in exact.arrays().items():
        rounded = getattr(back, field)
        assert rounded.dtype == np.float64 and not rounded.flags.writeable
        assert np.array_equal(rounded, value.astype(np.float32)), field
        np.testing.assert_allclose(rounded, value, rtol=2 ** -24, atol=1e-37, err_msg=field)
    for field in ('u_min', 'u_max'):  # the header stays float64
        assert np.array_equal(getattr(back, field), getattr(exact, field))
    assert back.threshold == exact.threshold and back.origin_ns == ORIGIN
    rows = exact.steps * enc.dim[1].size
    assert enc.data.size == enc.data_offset + (rows + 1) // 2
    assert encode(exact).data.size == enc.data_offset + rows


def test_float32_rows_are_the_slots_bytes_read_as_float32(solutions):
    """Read a version-2 message by the rule of docs/policy.md alone, without the decoder."""
    plan = _plan(solutions, 'cartpole', 'induced')
    enc = encode(plan.message(7, dtype='float32'))  # 7 x 32 values: an even count
    R = enc.dim[1].size
    values = enc.data[enc.data_offset:].astype('<f8').tobytes()
    rows = np.frombuffer(values, dtype='<f4').reshape(7, R)
    pol = plan.policy
    assert rows[3, 0] == np.float32(pol.k[3, 0])
    assert list(rows[3, 1:5]) == list(pol.K[3, 0].astype(np.float32))
    assert list(rows[6, 16:32]) == list(pol.gate_inv[6].ravel().astype(np.float32))


def test_an_odd_number_of_float32_values_is_padded_with_a_zero():
    def message(steps):  # nx = 1, nu = 2: R = 2 nu + nu nx + nx + 2 nu^2 = 15
        return PolicyMessage(origin_ns=ORIGIN, dt_ns=1, k=np.ones((steps, 2)),
                             K=np.ones((steps, 2, 1)), mx=np.ones((steps, 1)),
                             Sigma=np.ones((steps, 2, 2)), mu=np.ones((steps, 2)),
                             Su=-np.ones((steps, 2, 2)) + 2 * np.eye(2),
                             u_min=np.array([-1.0, -1.0]), u_max=np.array([1.0, 1.0]),
                             dtype='float32')
    odd, even = message(3), message(2)  # 45 and 30 values
    enc = encode(odd)
    assert enc.dim[1].size == 15 and enc.data.size == enc.data_offset + 23
    assert np.frombuffer(enc.data[-1:].astype('<f8').tobytes(), '<f4').tolist() == [1.0, 0.0]
    assert decode(*enc).equals(odd)
    assert encode(even).data.size == encode(even).data_offset + 15
    padded = enc.data.copy()
    padded[-1] = np.frombuffer(np.array([1.0, 0.5], '<f4').tobytes(), '<f8')[0]
    assert decode(enc.dim, enc.data_offset, padded).equals(odd)  # the pad is not read


def test_a_float64_message_of_the_first_format_still_decodes(solutions):
    """A version-1 message written by hand, as an older planner sends it."""
    plan = _plan(solutions, 'pendulum', 'induced')
    pol, H = plan.policy, 5
    R = 1 + 2 + 2 + 1 + 1 + 1 + 2 + 4
    header = [1, ORIGIN // 10 ** 9, ORIGIN % 10 ** 9, plan.dt_ns, H, 2, 1, 1, 1,
              pol.threshold, -2.0, 2.0]
    rows = np.hstack([pol.k[:H], pol.K[:H].reshape(H, 2), pol.mx[:H], pol.Sigma[:H, 0],
                      pol.mu[:H], pol.Su[:H, 0], pol.gate_mean[:H],
                      pol.gate_inv[:H].reshape(H, 4)])
    dim = [Dimension('step', H, H * R),
           Dimension('k:1,K:1x2,mx:2,Sigma:1x1,mu:1,Su:1x1,gate_mean:2,gate_inv:2x2', R, R)]
    back = decode(dim, 12, header + rows.ravel().tolist())
    assert back.dtype == 'float64' and back.equals(plan.message(H))
    assert np.array_equal(back.K, pol.K[:H]) and np.array_equal(back.gate_inv, pol.gate_inv[:H])


def test_a_float32_message_with_float64_sizes_is_refused(solutions):
    enc = encode(_plan(solutions, 'pendulum', 'none').message())
    data = enc.data.copy()
    data[0] = VERSION_FLOAT32  # float64 rows labelled float32: twice the values it needs
    with pytest.raises(PolicyMessageError, match='float32 rows'):
        decode(enc.dim, enc.data_offset, data)


def test_values_beyond_the_float32_range_and_unknown_dtypes_are_refused(solutions):
    plan = _plan(solutions, 'pendulum', 'none')
    huge = replace(plan.message(), mu=np.full_like(plan.message().mu, 1e39))
    with pytest.raises(ValueError, match='float32 range'):
        encode(replace(huge, dtype='float32'))
    assert decode(*encode(huge)).equals(huge)  # float64 carries it
    with pytest.raises(ValueError, match='policy dtype'):
        plan.message(dtype='float16')
