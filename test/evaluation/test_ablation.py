"""The ablation runner: one row per draw, the options reach the solver, the check seed."""
from __future__ import annotations

import pytest

from i2c_ros.evaluation import ablation


def test_a_row_per_draw_with_the_check_seed_column(capsys: pytest.CaptureFixture[str]) -> None:
    rows = ablation.run('pendulum', [0], {'schedule': 'expert'}, check_seed=777)
    assert len(rows) == 1 and len(rows[0]) == 6
    lin_p10, lin_p90, exp_p10, exp_p90, inside, check_p90 = rows[0]
    assert lin_p10 < lin_p90 and exp_p10 < exp_p90
    assert 0.0 <= inside <= 1.0
    assert check_p90 != exp_p90  # other noise, other percentile
    assert 'at rollout seed 777' in capsys.readouterr().out


def test_the_initial_alpha_reaches_the_solver(capsys: pytest.CaptureFixture[str]) -> None:
    ablation.main(['--task', 'pendulum', '--draws', '0', '--schedule', 'expert', '--json'])
    default = capsys.readouterr().out
    ablation.main(['--task', 'pendulum', '--draws', '0', '--schedule', 'expert',
                   '--alpha', '0.02', '--json'])
    doubled = capsys.readouterr().out
    assert '"alpha": 0.02' in doubled and '"alpha"' not in default
    first = [line for line in default.splitlines() if line.startswith('draw 0')]
    second = [line for line in doubled.splitlines() if line.startswith('draw 0')]
    assert first and second and first != second


def test_draw_ranges() -> None:
    assert ablation._draws('3') == [3]
    assert ablation._draws('0-2') == [0, 1, 2]
