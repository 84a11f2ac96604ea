"""Table 1 over input-prior draws (evaluation/draws_table.py) and the optional Ray pool."""
import importlib.util

import pytest

from i2c_ros.evaluation import draws_table
from i2c_ros.evaluation.protocol import Settings

COLUMNS = ['i2c_CE_E', 'i2c_CE_E_linear', 'i2c_CE_FF']


def test_cells_are_medians_over_the_draws_with_draw_zero_alongside(tmp_path):
    table = draws_table.run_draws(['pendulum'], COLUMNS, Settings.quick_settings(rollouts=5),
                                  draws=3, workers=1, progress=False)
    assert table.draws == [0, 1, 2]
    cell = table.cell('pendulum', 'i2c_CE_FF')
    values = sorted(table.results[d]['pendulum']['i2c_CE_FF'].p10 for d in range(3))
    assert cell['p10']['median'] == pytest.approx(values[1])
    assert (cell['p10']['min'], cell['p10']['max']) == pytest.approx((values[0], values[2]))
    assert cell['p10']['draw0'] == pytest.approx(table.results[0]['pendulum']['i2c_CE_FF'].p10)
    paths = draws_table.write(table, tmp_path)
    text = paths['md'].read_text()
    assert 'median over input-prior draws 0..2' in text and 'i2c (CE, FF)' in text
    assert len(paths['csv'].read_text().splitlines()) == 1 + 3 * len(COLUMNS)


@pytest.mark.skipif(importlib.util.find_spec('ray') is None, reason='ray is not installed')
def test_a_small_sweep_on_a_local_ray_instance_equals_the_local_pool():
    settings = Settings.quick_settings(rollouts=5)
    local = draws_table.run_draws(['pendulum'], ['i2c_CE_FF'], settings, draws=2, workers=1,
                                  progress=False)
    on_ray = draws_table.run_draws(['pendulum'], ['i2c_CE_FF'], settings, draws=2,
                                   progress=False, address='local')
    for d in (0, 1):
        assert on_ray.results[d]['pendulum']['i2c_CE_FF'].p90 == pytest.approx(
            local.results[d]['pendulum']['i2c_CE_FF'].p90)


def test_baseline_cells_report_convergence_and_iterations(tmp_path):
    """The draws page says on how many draws each baseline's stopping test fired; the
    CSV carries iterations, converged and seconds per draw."""
    settings = Settings.quick_settings(rollouts=3)
    settings.baseline_options['gps'] = {'max_iter': 300}
    table = draws_table.run_draws(['pendulum'], ['gps', 'ilqr', 'i2c_CE_FF'], settings,
                                  draws=2, workers=1, progress=False)
    lines = draws_table.convergence_lines(table)
    runs = {c: [table.results[d]['pendulum'][c] for d in (0, 1)] for c in ('gps', 'ilqr')}
    gps_its = sorted(int(r.info['iterations']) for r in runs['gps'])
    n_gps = sum(bool(r.info['converged']) for r in runs['gps'])
    assert gps_its[0] < 300 and n_gps >= 1  # GPS stops by its own test
    assert (f'- pendulum, GPS (S, FB): converged on {n_gps} of 2 draws, iterations median '
            f'{int(sum(gps_its) / 2)} [{gps_its[0]}-{gps_its[1]}]') in '\n'.join(lines)
    assert any('iLQR (CE, FB): converged on 0 of 2 draws, iterations median 5 [5-5]' in line
               for line in lines)  # the quick cap of 5
    assert not any('i2c' in line for line in lines)
    rows = draws_table.write(table, tmp_path)['csv'].read_text().splitlines()
    assert rows[0].endswith('iterations,converged,opt_seconds')
    gps_rows = [r.split(',') for r in rows[1:] if ',gps,' in r]
    assert sorted(int(r[9]) for r in gps_rows) == gps_its
