"""i2c against the project's iLQR on a robot task (i2c_ros.evaluation.peer)."""
import json

import numpy as np
import pytest

from i2c_ros.evaluation import peer
from i2c_ros.tasks.robots.shipped import double_pendulum


@pytest.fixture(scope='module')
def task():
    return double_pendulum(horizon=20)


@pytest.fixture(scope='module')
def figures(task):
    return peer.compare(task, iterations=5, rollouts=20, seed=3)


def test_compare_scores_both_plans_with_the_task_cost(figures) -> None:
    for name in ('i2c', 'ilqr'):
        row = figures[name]
        assert row['p10'] <= row['p50'] <= row['p90']
        assert np.isfinite(row['noiseless_cost'])
    ilqr = figures['ilqr']
    assert ilqr['noiseless_cost'] == pytest.approx(ilqr['nominal_cost'], rel=1e-9)
    assert figures['p90_ratio'] == figures['i2c']['p90'] / ilqr['p90']
    assert figures['noiseless_ratio'] == figures['i2c']['noiseless_cost'] / ilqr['noiseless_cost']


def test_seed_sweep_pairs_the_noise_draws_of_compare(task, figures) -> None:
    sweep = peer.seed_sweep(task, iterations=5, seeds=4, rollouts=20)
    assert [row['seed'] for row in sweep['seeds']] == [0, 1, 2, 3]
    row = sweep['seeds'][3]
    assert row['i2c_p90'] == pytest.approx(figures['i2c']['p90'], rel=1e-12)
    assert row['ilqr_p90'] == pytest.approx(figures['ilqr']['p90'], rel=1e-12)
    assert row['p90_gap_percent'] == pytest.approx(100 * (row['i2c_p90'] / row['ilqr_p90'] - 1))
    gaps = sorted(r['p90_gap_percent'] for r in sweep['seeds'])
    assert sweep['p90_gap_percent']['min'] == gaps[0]
    assert sweep['p90_gap_percent']['max'] == gaps[-1]
    assert sweep['seeds_i2c_p90_lower'] == sum(g < 0 for g in gaps)
    assert all(0.0 <= r['paired_i2c_lower'] <= 1.0 for r in sweep['seeds'])
    with pytest.raises(ValueError, match='seeds must be >= 1'):
        peer.seed_sweep(task, iterations=1, seeds=0)


def test_main_prints_the_sweep_as_json(capsys) -> None:
    assert peer.main(['double_pendulum', '2', '5', '--seeds', '2']) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['rollouts'] == 5 and len(out['seeds']) == 2
