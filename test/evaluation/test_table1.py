"""Table 1 (method page section 8): shape, keys and files of a quick run; CLI contract."""
import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from i2c_ros import cli
from i2c_ros.evaluation import protocol, table1
from i2c_ros.evaluation.protocol import ALL_COLUMNS, COLUMNS, TASKS, Settings

NINE = ('i2c_S_E', 'i2c_CE_E', 'i2c_S_FF', 'i2c_S_FB', 'i2c_CE_FF', 'i2c_CE_FB', 'tpfc',
        'ilqr', 'gps')
SUMMARY_KEYS = {'p10', 'p50', 'p90', 'success_rate'}


@pytest.fixture(scope='module')
def quick_table(tmp_path_factory):
    table = table1.run_table(TASKS, ALL_COLUMNS, Settings.quick_settings(), workers=2,
                             progress=False, command='pytest quick')
    out = tmp_path_factory.mktemp('table1')
    return table, table1.write(table, out)


def test_columns_are_the_papers_nine_plus_the_linear_execution_extra():
    assert COLUMNS == NINE
    assert ALL_COLUMNS == NINE + ('i2c_CE_E_linear',)
    assert set(protocol.PAPER) == set(TASKS)
    assert all(set(protocol.PAPER[t]) == set(NINE) for t in TASKS)


def test_jobs_share_one_optimisation_for_the_ce_expert_columns():
    items = protocol.jobs(TASKS, ALL_COLUMNS)
    assert len(items) == 2 * 9
    assert ('pendulum', ('i2c_CE_E', 'i2c_CE_E_linear')) in items
    assert items[0] == ('cartpole', ('gps',))  # the longest job first


def test_quick_table_shape_and_summary_keys(quick_table):
    table, _ = quick_table
    summary = table.summary()
    assert list(summary) == list(TASKS)
    for task in TASKS:
        assert tuple(summary[task]) == NINE
        for cell in summary[task].values():
            assert set(cell) == SUMMARY_KEYS
            assert cell['p10'] <= cell['p50'] <= cell['p90']
            assert 0.0 <= cell['success_rate'] <= 1.0
        assert tuple(table.results[task]) == ALL_COLUMNS
        for r in table.results[task].values():
            assert r.costs.shape == (10,) and np.all(np.isfinite(r.costs))


def test_expert_and_linear_execution_of_one_solution(quick_table):
    table, _ = quick_table
    for task in TASKS:
        e, lin = table.results[task]['i2c_CE_E'], table.results[task]['i2c_CE_E_linear']
        assert e.opt_seconds == lin.opt_seconds  # the same optimisation
        assert 0.0 <= e.gate_inside <= 1.0 and np.isnan(lin.gate_inside)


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


def test_target_checks_read_the_numbers(quick_table):
    table, _ = quick_table
    checks = table1.check_targets(table)
    assert len(checks) == 2 * 4 * len(TASKS)
    assert all(isinstance(holds, bool) for _, holds, _ in checks)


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
