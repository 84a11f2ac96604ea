"""Table 1 (method section 8): what the protocol runs, and the files of a quick run.

The quick run is made twice: over a process pool (as the CLI runs it) and in this process
with every rollout the protocol makes recorded, so the tests can read what each column
was executed with: the plant noise actually applied (recovered from the states as
``x_{t+1} - f(x_t, u_t)``), the controller and its chi-squared gate (method section 4),
and the costs and success flags scored from those rollouts (method sections 1 and 8).
"""
import csv
import inspect
import json
import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.stats import chi2

from i2c_ros import cli
from i2c_ros.evaluation import protocol, table1
from i2c_ros.evaluation.protocol import ALL_COLUMNS, COLUMNS, SPECS, TASKS, ColumnResult, Settings
from i2c_ros.evaluation.rollouts import Rollouts
from i2c_ros.solver.policy import Policy
from i2c_ros.tasks import Task

NINE = ('i2c_S_E', 'i2c_CE_E', 'i2c_S_FF', 'i2c_S_FB', 'i2c_CE_FF', 'i2c_CE_FB', 'tpfc',
        'ilqr', 'gps')
SUMMARY_KEYS = {'p10', 'p50', 'p90', 'success_rate'}


PROTOCOL_NOISE = {'pendulum': 1e-3, 'cartpole': 1e-6}
"""Plant process noise of the protocol, ``Sigma_eta = v I`` (method section 8)."""
EXPERT = ('i2c_S_E', 'i2c_CE_E')


@dataclass
class Recorded:
    """One :func:`protocol.rollout` call made while evaluating a column."""

    task: Task
    policy: Policy
    arguments: dict
    out: Rollouts

    @property
    def noise(self) -> np.ndarray:
        """The plant noise applied at every step, ``x_{t+1} - f(x_t, u_t)``: ``(N, H, nx)``."""
        X, U = self.out.states, self.out.inputs
        H = U.shape[1]
        return np.stack([X[:, t + 1] - self.task.dynamics(X[:, t], U[:, t])
                         for t in range(H)], axis=1)


@pytest.fixture(scope='module')
def quick_table(tmp_path_factory):
    table = table1.run_table(TASKS, ALL_COLUMNS, Settings.quick_settings(), workers=2,
                             progress=False, command='pytest quick')
    out = tmp_path_factory.mktemp('table1')
    return table, table1.write(table, out)


@pytest.fixture(scope='module')
def recorded():
    """The quick table in this process; ``(table, {(task, column): {'noisy', 'quiet'}})``.

    ``noisy`` is the protocol's stochastic rollout batch of the column, ``quiet`` its
    noise-free rollout (``process_noise`` zero).
    """
    real_rollout, real_evaluate = protocol.rollout, protocol.evaluate_policy
    signature = inspect.signature(real_rollout)
    calls: dict[tuple[str, str], dict[str, Recorded]] = {}
    column: list[tuple[str, str]] = []

    def rollout(*args, **kwargs):
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()
        out = real_rollout(*args, **kwargs)
        noise = bound.arguments['process_noise']
        kind = 'quiet' if noise is not None and not np.any(noise) else 'noisy'
        slot = calls.setdefault(column[-1], {})
        assert kind not in slot, f'{column[-1]}: a second {kind} rollout'
        slot[kind] = Recorded(bound.arguments['task'], bound.arguments['policy'],
                              dict(bound.arguments), out)
        return out

    def evaluate_policy(task, policy, spec, *args, **kwargs):
        column.append((task.name, spec.name))
        return real_evaluate(task, policy, spec, *args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(protocol, 'rollout', rollout)
        mp.setattr(protocol, 'evaluate_policy', evaluate_policy)
        table = table1.run_table(TASKS, ALL_COLUMNS, Settings.quick_settings(), workers=1,
                                 progress=False)
    assert set(calls) == {(t, c) for t in TASKS for c in ALL_COLUMNS}
    assert all(set(slot) == {'noisy', 'quiet'} for slot in calls.values())
    return table, calls


def test_columns_are_the_papers_nine_plus_the_linear_execution_extra():
    assert COLUMNS == NINE
    assert ALL_COLUMNS == NINE + ('i2c_CE_E_linear',)
    assert set(protocol.PAPER) == set(TASKS)
    assert all(set(protocol.PAPER[t]) == set(NINE) for t in TASKS)


def test_jobs_share_one_optimisation_for_the_ce_expert_columns():
    items = protocol.jobs(TASKS, ALL_COLUMNS)
    assert len(items) == 2 * 9
    assert ('pendulum', ('i2c_CE_E', 'i2c_CE_E_linear')) in items
    assert items[0] == ('pendulum', ('ilqr',))  # the longest job first


@pytest.mark.parametrize('name', TASKS)
def test_protocol_tasks_have_the_protocols_plant_noise(name):
    """Section 8: pendulum ``1e-3 I_2``, cartpole ``1e-6 I_4``, fixed ``x0``, in the full
    protocol and in the quick variant."""
    nx = {'pendulum': 2, 'cartpole': 4}[name]
    for settings in (Settings(), Settings.quick_settings()):
        task = protocol.make_task(name, settings)
        np.testing.assert_array_equal(task.process_noise, PROTOCOL_NOISE[name] * np.eye(nx))
    assert protocol.make_task(name, Settings()).horizon == {'pendulum': 100,
                                                            'cartpole': 500}[name]
    assert Settings().rollouts == 100


@pytest.mark.parametrize('name', TASKS)
def test_rollouts_run_on_the_protocols_stochastic_plant(recorded, name):
    """Section 8: every column's rollouts get plant noise ``N(0, v I)`` with the protocol's
    ``v``, from the fixed ``x0``; the noise-free rollout gets none."""
    table, calls = recorded
    settings = table.settings
    for column in ALL_COLUMNS:
        noisy, quiet = calls[name, column]['noisy'], calls[name, column]['quiet']
        assert noisy.arguments['n'] == settings.rollouts
        np.testing.assert_array_equal(noisy.task.process_noise,
                                      PROTOCOL_NOISE[name] * np.eye(noisy.task.nx))
        assert np.all(noisy.out.states[:, 0] == noisy.task.x0)
        eta = noisy.noise.reshape(-1, noisy.task.nx)
        ratio = np.diag(eta.T @ eta / eta.shape[0]) / PROTOCOL_NOISE[name]
        assert np.all((ratio > 0.7) & (ratio < 1.4)), (column, ratio)
        assert np.abs(quiet.noise).max() < 1e-12
        np.testing.assert_allclose(table.results[name][column].noiseless_cost,
                                   quiet.out.costs[0], rtol=1e-12)


@pytest.mark.parametrize('name', TASKS)
def test_every_column_faces_the_same_noise_sequences(recorded, name):
    """Section 8, fixed recorded seeds: the noise the plant applied is the same draw, rollout
    by rollout and step by step, in every column (each controller faces the same plant)."""
    _, calls = recorded
    reference = calls[name, 'i2c_CE_E']['noisy'].noise
    for column in ALL_COLUMNS:
        eta = calls[name, column]['noisy'].noise
        assert eta.shape == reference.shape
        np.testing.assert_allclose(eta, reference, rtol=0, atol=1e-12, err_msg=column)
    assert np.abs(reference).max() > 10 * 1e-12  # the comparison is not between zeros


def test_pool_and_in_process_runs_score_the_same_rollouts(quick_table, recorded):
    """Process workers use the same seeds as one process: identical costs per column."""
    pooled, in_process = quick_table[0], recorded[0]
    for task in TASKS:
        for column in ALL_COLUMNS:
            np.testing.assert_array_equal(pooled.results[task][column].costs,
                                          in_process.results[task][column].costs)


def _gate_probability(policy: Policy) -> float:
    """0.95 per step, or per trajectory (union bound: 0.05 / H per step)."""
    return 1.0 - 0.05 / policy.horizon if policy.per_trajectory else 0.95


def _expert_inputs(policy: Policy, X: np.ndarray, task: Task):
    """Method section 4, written out: ``k + K x`` inside ``d' S^-1 d <= chi2_nx^-1(p)``,
    else the open-loop mean ``mu``; clipped. ``N(c, S)`` is the policy's gate distribution
    (the posterior state, or the state distribution the policy induces on the plant).
    Returns the inputs, gate flags and margin."""
    threshold = chi2.ppf(_gate_probability(policy), task.nx)
    U = np.empty(X.shape[:2] + (task.nu,))
    inside = np.empty(X.shape[:2], dtype=bool)
    margin = np.empty(X.shape[:2])
    for t in range(X.shape[1]):
        centre = policy.mx[t] if policy.gate_mean is None else policy.gate_mean[t]
        d = X[:, t] - centre
        if policy.gate_inv is None:
            m2 = np.einsum('bi,bi->b', d, np.linalg.solve(policy.Sx[t], d.T).T)
        else:
            m2 = np.einsum('bi,ij,bj->b', d, policy.gate_inv[t], d)
        inside[:, t] = m2 <= threshold
        margin[:, t] = np.abs(m2 - threshold) / threshold
        fb = policy.k[t] + X[:, t] @ policy.K[t].T
        U[:, t] = np.clip(np.where(inside[:, t, None], fb, policy.mu[t]), task.u_min,
                          task.u_max)
    return U, inside, margin


@pytest.mark.parametrize('name', TASKS)
def test_expert_columns_execute_the_chi_squared_expert_controller(recorded, name):
    """Section 4 / 8: the E columns apply ``k + K x`` only inside the 0.95 chi-squared
    region (of the task's real dimension) of the gate distribution and the open-loop
    input outside; every other i2c column applies ``k + K x`` everywhere. The CE E column
    gates on the distribution the policy induces on the plant, inside for most steps."""
    table, calls = recorded
    for column in ALL_COLUMNS:
        call = calls[name, column]['noisy']
        pol, task, out = call.policy, call.task, call.out
        X = out.states[:, :-1]
        if column in EXPERT:
            assert pol.expert
            assert pol.threshold == pytest.approx(chi2.ppf(_gate_probability(pol), task.nx),
                                                  rel=1e-12)
            U, inside, margin = _expert_inputs(pol, X, task)
            clear = margin > 1e-9
            np.testing.assert_allclose(out.inputs[clear], U[clear], rtol=0, atol=1e-12,
                                       err_msg=column)
            assert table.results[name][column].gate_inside == pytest.approx(inside.mean())
            if column == 'i2c_CE_E':  # the induced gate holds the plant's states
                assert pol.gate_mean is not None and pol.per_trajectory
                assert inside.mean() > 0.8, inside.mean()
        else:
            assert not pol.expert and np.isnan(table.results[name][column].gate_inside)
            if SPECS[column].solver == 'i2c':
                fb = pol.k[None] + np.einsum('tij,btj->bti', pol.K, X)
                np.testing.assert_allclose(out.inputs, np.clip(fb, task.u_min, task.u_max),
                                           rtol=0, atol=1e-12, err_msg=column)


@pytest.mark.parametrize('name', TASKS)
def test_ce_expert_and_its_linear_execution_share_one_solution(recorded, name):
    table, calls = recorded
    e, lin = calls[name, 'i2c_CE_E']['noisy'].policy, calls[name, 'i2c_CE_E_linear'][
        'noisy'].policy
    for field in ('K', 'k', 'Sigma', 'mx', 'Sx', 'mu', 'Su'):
        np.testing.assert_array_equal(getattr(e, field), getattr(lin, field))
    results = table.results[name]
    assert results['i2c_CE_E'].opt_seconds == results['i2c_CE_E_linear'].opt_seconds


def _gate_policy(nx: int) -> Policy:
    """One step, ``mx = 0``, ``Sx = diag(1..nx) / 100``; ``k + K x`` and ``mu`` far apart."""
    return Policy(K=np.full((1, 1, nx), 0.5), k=np.array([[0.25]]),
                  Sigma=np.array([[[0.1]]]), mx=np.zeros((1, nx)),
                  Sx=np.diag(np.arange(1.0, nx + 1) / 100.0)[None],
                  mu=np.array([[-1.5]]), Su=np.array([[[2.0]]]), u_min=np.array([-10.0]),
                  u_max=np.array([10.0]))


@pytest.mark.parametrize('nx', [2, 4])
def test_expert_executor_gates_at_the_chi_squared_quantile(nx):
    """Section 4: the E column's executor falls back to the open-loop input ``mu`` just
    outside ``chi2_nx^-1(0.95)`` (5.99 for nx = 2, 9.49 for nx = 4) and applies
    ``k + K x`` just inside; the research code's fixed threshold 6 is wrong for both (a
    point at 5.995 is outside for nx = 2, one at 8 inside for nx = 4)."""
    base = _gate_policy(nx)
    expert = protocol.executed_policy(base, SPECS['i2c_CE_E'])
    linear = protocol.executed_policy(base, SPECS['i2c_CE_E_linear'])
    threshold = chi2.ppf(0.95, nx)
    direction = np.ones(nx) / np.sqrt(np.sum(1.0 / np.diag(base.Sx[0])))  # d'Sx^-1 d = 1
    probes = [threshold * (1 - 1e-6), threshold * (1 + 1e-6), {2: 5.995, 4: 8.0}[nx]]
    for m2 in probes:
        x = np.sqrt(m2) * direction
        fb = 0.25 + 0.5 * x.sum()
        inside = m2 <= threshold
        action = expert.act(0, x)
        assert action.inside == inside, m2
        np.testing.assert_allclose(action.u, [fb if inside else -1.5], rtol=1e-12)
        np.testing.assert_allclose(action.cov, base.Sigma[0] if inside else base.Su[0])
        u, flags = expert.mean_batch(0, x[None])
        assert flags[0] == inside and u[0, 0] == pytest.approx(fb if inside else -1.5)
        assert linear.act(0, x).inside and linear.act(0, x).u[0] == pytest.approx(fb)
    assert protocol.executed_policy(base, SPECS['tpfc']) is base


def test_summary_is_read_from_the_rollout_costs(recorded):
    """Section 8: each cell's p10 / p50 / p90 are percentiles (x1e3) of ``J`` (section 1,
    written out per step here) of the column's rollouts, success is ``cos(theta_H) > 0.95``."""
    table, calls = recorded
    summary = table.summary()
    assert list(summary) == list(TASKS)
    for name in TASKS:
        assert tuple(summary[name]) == NINE and tuple(table.results[name]) == ALL_COLUMNS
        for column in ALL_COLUMNS:
            call = calls[name, column]['noisy']
            task, X, U = call.task, call.out.states, call.out.inputs
            H = U.shape[1]
            J = np.zeros(X.shape[0])
            for t in range(H):
                e = np.concatenate([task.phi(X[:, t]), U[:, t]], axis=1) - task.z_target
                q = e[:, :task.nphi]
                r = e[:, task.nphi:]
                J += np.einsum('bi,ij,bj->b', q, task.Q, q) + np.einsum('bi,ij,bj->b', r,
                                                                        task.R, r)
            eT = task.phi_T(X[:, H]) - task.zT_target
            J += np.einsum('bi,ij,bj->b', eT, task.Qf, eT)
            result = table.results[name][column]
            assert result.costs.shape == (table.settings.rollouts,)
            assert np.all(np.isfinite(J))
            np.testing.assert_allclose(result.costs, J, rtol=1e-12)
            cos_final = np.cos(X[:, -1, task.upright_index])
            np.testing.assert_array_equal(result.cos_final, cos_final)
            if column in COLUMNS:
                expected = dict(zip(('p10', 'p50', 'p90'), np.percentile(J, [10, 50, 90]) / 1e3))
                expected['success_rate'] = float(np.mean(cos_final > 0.95))
                assert summary[name][column] == pytest.approx(expected, rel=1e-12)


def test_success_rate_counts_strictly_upright_ends():
    r = ColumnResult('pendulum', 'i2c_CE_E', np.arange(1.0, 11.0) * 1e3,
                     np.array([0.951, 0.95, -1.0, 0.99, 0.2, 1.0, 0.94, 0.96, 0.0, -0.5]),
                     0.0, 0.0, float('nan'))
    assert r.success_rate == 0.4
    assert (r.p10, r.p50, r.p90) == pytest.approx((1.9, 5.5, 9.1))


def test_files_markdown_csv_png(quick_table):
    table, paths = quick_table
    md = paths['md'].read_text()
    assert '(paper 12.81, 17.11)' in md and '(paper 81.83, 83.87)' in md
    assert 'i2c_CE_E_linear' in md and 'Quick run' in md and 'nproc' in md
    header = [line for line in md.splitlines() if line.startswith('| task | i2c_S_E')]
    assert header and header[0].count('|') == len(ALL_COLUMNS) + 2
    with paths['csv'].open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(TASKS) * len(ALL_COLUMNS)
    assert set(table1.CSV_FIELDS) == set(rows[0])
    ce = next(r for r in rows if r['task'] == 'pendulum' and r['column'] == 'i2c_CE_E')
    assert float(ce['paper_p10']) == 12.81 and float(ce['paper_p90']) == 17.11
    assert paths['png'].stat().st_size > 10_000
    assert paths['png'].read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def _result(task: str, column: str, p10: float, p90: float) -> ColumnResult:
    """A result whose 10th and 90th cost percentiles are ``p10``, ``p90`` (x1e3)."""
    a, b = p10 - (p90 - p10) / 8, p90 + (p90 - p10) / 8
    return ColumnResult(task, column, np.linspace(a, b, 11) * 1e3, np.ones(11), 0.0, 0.0,
                        float('nan'))


TARGET_CELLS = {
    'i2c_S_E': (13.4, 21.5), 'i2c_CE_E': (12.9, 16.0), 'i2c_S_FF': (12.5, 22.0),
    'i2c_S_FB': (19.2, 21.4), 'i2c_CE_FF': (13.0, 26.8), 'i2c_CE_FB': (19.5, 22.3),
    'tpfc': (18.1, 26.3), 'ilqr': (23.3, 26.5), 'gps': (19.4, 20.9),
    'i2c_CE_E_linear': (13.5, 17.5)}


def _target_table(**changes: tuple[float, float]) -> table1.Table:
    cells = {**TARGET_CELLS, **changes}
    results = {'pendulum': {c: _result('pendulum', c, *cells[c]) for c in ALL_COLUMNS}}
    return table1.Table(results, Settings.quick_settings(), 0.0, 1)


def test_target_checks_read_the_numbers():
    """The four targets of method section 8 for (CE, E), for the expert and the linear execution."""
    checks = table1.check_targets(_target_table())
    assert [holds for _, holds, _ in checks] == [True, True, True, True,
                                                 True, False, True, False]
    claims = [claim for claim, _, _ in checks]
    assert claims[0] == 'pendulum, i2c_CE_E: lowest 90th percentile of the nine columns'
    assert claims[7] == "pendulum, i2c_CE_E_linear: p90 <= 17.11e3 (the paper's)"
    numbers = [n for _, _, n in checks]
    assert numbers[0] == '16.00 vs the lowest other, gps 20.90'
    assert numbers[1] == '12.90 vs i2c_S_FF 12.50 (+3.2 %)'
    assert numbers[2] == '3.10 vs 13.80'
    assert numbers[5] == '13.50 vs i2c_S_FF 12.50 (+8.0 %)'


@pytest.mark.parametrize('changes, flipped', [
    ({'gps': (14.0, 15.9)}, [0, 4]),           # another column has a lower p90
    ({'tpfc': (12.2, 26.3)}, [1]),             # an open-loop p10 more than 5 % lower
    ({'i2c_CE_FF': (18.0, 21.0)}, [2, 6]),     # (CE, FF) spread below ours
    ({'i2c_CE_E': (12.9, 17.2)}, [3]),         # above the paper's 17.11
])
def test_each_target_check_turns_with_its_numbers(changes, flipped):
    base = [holds for _, holds, _ in table1.check_targets(_target_table())]
    now = [holds for _, holds, _ in table1.check_targets(_target_table(**changes))]
    assert [i for i, (a, b) in enumerate(zip(base, now)) if a != b] == flipped


def test_cli_json_keys_and_exit_code(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'table1', '--quick', '--json',
                          '--out', str(tmp_path)], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert list(result) == list(TASKS)
    for task in TASKS:
        assert list(result[task]) == list(NINE)
        assert all(set(cell) == SUMMARY_KEYS for cell in result[task].values())
    assert (tmp_path / 'table1.md').exists() and (tmp_path / 'table1.csv').exists()
    assert 'table1:' in out.stderr and ' s with ' in out.stderr


@pytest.mark.parametrize('args, message', [
    (['--tasks', 'acrobot'], "unknown task 'acrobot'"),
    (['--columns', 'i2c_CE_E,magic'], "unknown column 'magic'"),
    (['--rollouts', '0'], 'rollouts'),
    (['--workers', '0'], 'workers'),
])
def test_bad_arguments_one_line_nonzero_exit(args, message, capsys, tmp_path):
    code = cli.main(['table1', '--quick', '--out', str(tmp_path), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0
    assert len(err) == 1 and err[0].startswith('i2c-ros table1: error:') and message in err[0]


def test_bad_task_via_subprocess_has_no_traceback():
    out = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'table1', '--tasks', 'foo'],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert 'Traceback' not in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_cli_quick_run_is_marked_and_writes_where_it_says(tmp_path):
    """A quick run says where it writes, is marked quick and is not target-checked."""
    out = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'table1', '--quick',
                          '--tasks', 'pendulum', '--columns', 'i2c_CE_E'],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    target = tmp_path / 'table1-quick'
    assert f'writing to {target}' in out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ['table1-quick']
    text = (target / 'table1.md').read_text()
    assert '**Quick run**' in text and 'not checked: a quick run is not the protocol' in text
    assert 'holds' not in text
