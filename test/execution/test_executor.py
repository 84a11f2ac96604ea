"""Plant-side execution of the policy message equals the planner's own controller."""
import math
from dataclasses import replace

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.execution.executor import NO_POLICY, NON_FINITE, OK, STALE, Executor, step_cost_us
from i2c_ros.execution.policy_step import policy_step
from i2c_ros.planner.receding_horizon import Plan, RecedingHorizon
from i2c_ros.wire.policy_message import decode, encode

ORIGIN = 1_700_000_000 * 1_000_000_000 + 123_456_789


def _plan(solutions, name, expert):
    task, sol = solutions[name]
    return Plan(sol, sol.policy.gated(expert, 0.95), ORIGIN, int(round(task.dt * 1e9)))


def _executor(plan, **kwargs):
    """An executor holding ``plan``'s policy after the wire round trip."""
    pol = plan.policy
    ex = Executor(pol.mx.shape[1], pol.k.shape[1], **kwargs)
    assert ex.update(decode(*encode(plan.message())), plan.origin_ns) is None
    return ex


def _compare(plan, ex, stamps, states):
    inside = outside = 0
    for s, x in zip(stamps, states):
        want = plan.act(x, int(s))
        got = ex.command(x, int(s))
        assert got.status == OK and got.step == plan.index(int(s))
        assert got.inside == want.inside
        np.testing.assert_allclose(got.u, want.u, rtol=0, atol=1e-9)
        np.testing.assert_allclose(got.cov, want.cov, rtol=0, atol=1e-9)
        inside += want.inside
        outside += not want.inside
    return inside, outside


@pytest.mark.parametrize('name', ['pendulum', 'cartpole'])
@pytest.mark.parametrize('expert', [True, False])
def test_the_executor_equals_the_planners_controller(solutions, name, expert):
    plan = _plan(solutions, name, expert)
    ex = _executor(plan, policy_timeout=0.0)  # the whole horizon (the pendulum's is 3 s)
    rng = np.random.default_rng(7)
    H, dt = plan.policy.horizon, plan.dt_ns
    n = 600
    # stamps on and between steps, from a little before the start to the last covered ns
    stamps = ORIGIN + rng.integers(-dt // 3, H * dt + 1, size=n)
    stamps[:4] = (ORIGIN, ORIGIN + H * dt, ORIGIN + dt // 2, ORIGIN + 3 * dt // 2)
    sol = solutions[name][1]
    scale = rng.choice([0.01, 0.1, 1.0], size=(n, 1))
    states = sol.state_mean[[plan.index(int(s)) for s in stamps]] + \
        scale * rng.standard_normal((n, sol.state_mean.shape[1]))
    inside, outside = _compare(plan, ex, stamps, states)
    if expert:
        assert inside > 50 and outside > 50, (inside, outside)
    else:
        assert outside == 0


def test_the_executor_follows_a_receding_horizon_replan():
    """The planner's own path: warm-up, replan on a stamped state, the gated expert plan."""
    planner = RecedingHorizon(tasks.pendulum(horizon=40),
                              {'iterations_per_replan': 3, 'warmup_iterations': 20})
    planner.warm_up()
    planner.adopt_origin(ORIGIN)
    x0 = planner.plan.solution.state_mean[2]
    planner.replan(x0, ORIGIN + 2 * planner.plan.dt_ns)
    plan = planner.plan
    assert plan.policy.expert
    ex = _executor(plan, policy_timeout=0.0)
    rng = np.random.default_rng(3)
    stamps = plan.origin_ns + np.arange(0, 40) * plan.dt_ns + 7
    states = x0 + 0.3 * rng.standard_normal((40, 2))
    _compare(plan, ex, stamps, states)


def test_no_policy_and_a_stale_one_give_zero_effort(solutions):
    plan = _plan(solutions, 'cartpole', True)
    x = solutions['cartpole'][1].state_mean[0]
    empty = Executor(4, 1)
    c = empty.command(x, ORIGIN)
    assert c.status == NO_POLICY and c.step == -1 and not c.u.any() and not c.cov.any()
    span = plan.policy.horizon * plan.dt_ns  # 100 steps of 4 ms: 0.4 s < policy_timeout
    ex = _executor(plan, policy_timeout=0.5)
    assert ex.command(x, ORIGIN + span).status == OK
    assert ex.command(x, ORIGIN + span).step == plan.policy.horizon - 1
    c = ex.command(x, ORIGIN + span + 1)
    assert c.status == STALE and not c.u.any() and not c.cov.any()
    short = _executor(plan, policy_timeout=0.1)
    u = short.command(x, ORIGIN + 100_000_000).u
    assert short.command(x, ORIGIN + 100_000_000).status == OK and u.any()
    assert short.command(x, ORIGIN + 100_000_001).status == STALE
    short.policy_timeout = 0.2
    assert short.command(x, ORIGIN + 100_000_001).status == OK
    short.policy_timeout = 0.0  # no timeout: the horizon alone
    assert short.command(x, ORIGIN + span).status == OK
    short.clear()
    assert short.command(x, ORIGIN).status == NO_POLICY


def test_the_command_is_clipped_to_the_limits(solutions):
    plan = _plan(solutions, 'cartpole', False)
    ex = _executor(plan)
    pol = plan.policy
    t = 10
    for sign in (1.0, -1.0):
        # a state far along the gain direction: the unclipped law exceeds the limit
        x = pol.mx[t] + sign * 50.0 * pol.K[t, 0] / np.linalg.norm(pol.K[t, 0])
        raw = pol.k[t] + pol.K[t] @ x
        assert abs(raw[0]) > 5.0
        c = ex.command(x, ORIGIN + t * plan.dt_ns)
        assert c.status == OK and c.u[0] == math.copysign(5.0, raw[0])
        assert c.u[0] == plan.act(x, ORIGIN + t * plan.dt_ns).u[0]


def test_a_policy_from_the_future_is_refused_and_the_held_one_stays(solutions):
    plan = _plan(solutions, 'pendulum', True)
    ex = _executor(plan, future_tolerance=0.02)
    held = ex.policy
    x = solutions['pendulum'][1].state_mean[1]
    now = ORIGIN + plan.dt_ns
    before = ex.command(x, now).u.copy()
    future = replace(plan.message(), origin_ns=now + 20_000_001,
                     k=np.full_like(held.k, 0.25), K=np.zeros_like(held.K))
    reason = ex.update(future, now)
    assert reason is not None and 'in the future' in reason
    assert ex.policy is held and np.array_equal(ex.command(x, now).u, before)
    near = replace(future, origin_ns=now + 20_000_000)
    assert ex.update(near, now) is None and ex.policy is near
    x0 = held.gate_mean[0]  # the centre of step 0's gate: inside
    old = plan.act(x0, ORIGIN)
    c = ex.command(x0, now)
    assert c.step == 0 and c.inside and old.inside
    assert c.u[0] == 0.25 and old.u[0] != 0.25  # the new policy's law: u = 0.25
    assert len(policy_step.signatures) == 1  # writable arrays were frozen, not recompiled


def test_an_older_stale_or_foreign_policy_is_refused(solutions):
    plan = _plan(solutions, 'pendulum', False)
    ex = _executor(plan, policy_timeout=0.5)
    message = ex.policy
    assert 'before the one held' in ex.update(replace(message, origin_ns=ORIGIN - 1), ORIGIN)
    assert ex.update(replace(message, origin_ns=ORIGIN), ORIGIN) is None  # same start: a replan
    assert 'stale on arrival' in ex.update(message, ORIGIN + 500_000_001)
    assert ex.policy is not None
    other = decode(*encode(_plan(solutions, 'cartpole', False).message()))
    assert 'nx = 4' in ex.update(other, ORIGIN)
    with pytest.raises(ValueError):
        Executor(2, 1, policy_timeout=-1.0)


def test_a_non_finite_command_becomes_zero_effort(solutions):
    plan = _plan(solutions, 'pendulum', False)
    ex = _executor(plan)
    c = ex.command(np.array([np.nan, 0.0]), ORIGIN)
    assert c.status == NON_FINITE and not c.u.any()
    assert ex.command(np.zeros(2), ORIGIN).status == OK


def test_step_cost_is_measured(solutions):
    plan = _plan(solutions, 'cartpole', True)
    us = step_cost_us(_executor(plan), solutions['cartpole'][1].state_mean[3],
                      ORIGIN + 3 * plan.dt_ns, repeats=200)
    assert 0.0 < us < 1e4


def test_a_compact_default_policy_holds_for_its_steps_only(solutions):
    """The planner's default message (44 float32 steps of the cartpole at 25 Hz): the
    planner's command to float32 rounding within its span, zero effort past its end, and
    refused once stale on arrival, although the plan and ``policy_timeout`` go on."""
    plan = _plan(solutions, 'cartpole', True)
    message = decode(*encode(plan.message(-1, 'float32', 1 / 25.0)))
    assert message.steps == 44 and message.dtype == 'float32'
    ex = Executor(4, 1, policy_timeout=0.5)
    assert ex.update(message, ORIGIN) is None
    states = solutions['cartpole'][1].state_mean
    for t in (0, 10, 43):
        stamp = ORIGIN + t * plan.dt_ns
        got, want = ex.command(states[t], stamp), plan.act(states[t], stamp)
        assert got.status == OK and got.step == t and got.inside == want.inside
        np.testing.assert_allclose(got.u, want.u, rtol=1e-5, atol=1e-5)
    assert ex.command(states[43], ORIGIN + 44 * plan.dt_ns).status == OK  # rounds to 43
    past = ex.command(states[44], ORIGIN + 44 * plan.dt_ns + 1)
    assert past.status == STALE and not past.u.any()
    assert plan.index(ORIGIN + 50 * plan.dt_ns) == 50  # the planner itself goes on
    late = Executor(4, 1, policy_timeout=0.5)
    assert 'stale on arrival' in late.update(message, ORIGIN + 44 * plan.dt_ns + 1)
