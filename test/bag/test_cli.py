"""``i2c-ros analyze`` as a user runs it: a subprocess, its output and its exit code."""
from __future__ import annotations

import base64
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from bagdata import Run

ROOT = Path(__file__).resolve().parents[2]
REQUIRED = ('duration_s', 'topics', 'cost', 'time_to_upright_s', 'command_latency_ms_p50',
            'command_latency_ms_p99', 'solve_ms_p50', 'solve_ms_p99', 'saturation_fraction')


def cli(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', 'i2c_ros.cli', *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def test_json_has_the_documented_keys(run: Run, mcap_bag: Path) -> None:
    p = cli('analyze', str(mcap_bag), '--json')
    assert p.returncode == 0, p.stderr
    assert p.stderr == ''
    out = json.loads(p.stdout)
    for key in REQUIRED:
        assert key in out
    assert out['topics']['state'] == {'count': run.n, 'rate_hz': pytest.approx(20.0),
                                      'type': 'sensor_msgs/msg/JointState'}
    assert out['cost'] > 0 and out['saturation_fraction'] > 0


def test_missing_data_is_null(tmp_path: Path) -> None:
    from bagdata import TYPES, make_run, write_mcap

    run = make_run(n=30, plan_every=100)
    run.events = [e for e in run.events if e[1] == 'state']
    bag = write_mcap(run, tmp_path / 'states.mcap')
    out = json.loads(cli('analyze', str(bag), '--json').stdout)
    assert list(out['topics']) == ['state'] and TYPES['state'] == out['topics']['state']['type']
    for key in ('command_latency_ms_p50', 'command_latency_ms_p99', 'solve_ms_p50',
                'solve_ms_p99', 'saturation_fraction', 'time_to_upright_s'):
        assert out[key] is None
    assert out['cost'] > 0  # states with zero held command still have a cost


def test_text_summary_plots_and_report(mcap_bag: Path, tmp_path: Path) -> None:
    plots, report = tmp_path / 'plots', tmp_path / 'report.html'
    p = cli('analyze', str(mcap_bag), '--plots', str(plots), '--report', str(report))
    assert p.returncode == 0, p.stderr
    assert 'cost J:' in p.stdout and 'time to upright:' in p.stdout
    pngs = sorted(plots.glob('*.png'))
    assert [f.stem for f in pngs] == sorted(['states_commands', 'phase_portrait', 'latency',
                                             'solve_time_hist', 'diagnostics',
                                             'cost_per_second'])
    for f in pngs:
        assert f.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and f.stat().st_size > 5000
    text = report.read_text()
    images = re.findall(r'<img[^>]*src="data:image/png;base64,([A-Za-z0-9+/=]*)"', text)
    assert len(images) == 6
    for b64 in images:
        assert base64.b64decode(b64)[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'http://' not in text and 'https://' not in text


def _single_error_line(p: subprocess.CompletedProcess[str]) -> str:
    assert p.returncode != 0
    assert 'Traceback' not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert p.stdout == ''
    return lines[0]


@pytest.mark.parametrize('kind', ['missing', 'empty', 'not-mcap', 'corrupt', 'garbage-tail'])
def test_bad_files_give_one_line(kind: str, mcap_bag: Path, tmp_path: Path) -> None:
    path = tmp_path / f'{kind}.mcap'
    data = mcap_bag.read_bytes()
    if kind == 'empty':
        path.write_bytes(b'')
    elif kind == 'not-mcap':
        path.write_bytes(b'PK\x03\x04' + bytes(range(256)) * 8)
    elif kind == 'corrupt':
        damaged = bytearray(data)
        for i in range(len(data) // 3, len(data) // 3 + 500):
            damaged[i] ^= 0xFF
        path.write_bytes(bytes(damaged))
    elif kind == 'garbage-tail':
        path.write_bytes(data[:8] + bytes(range(256)) * 40)
    line = _single_error_line(cli('analyze', str(path), '--json'))
    assert line.startswith('i2c-ros analyze: error:') and str(path) in line


def test_truncated_file_is_analysed_with_a_warning(run: Run, mcap_bag: Path,
                                                   tmp_path: Path) -> None:
    data = mcap_bag.read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[: int(len(data) * 0.6)])
    p = cli('analyze', str(cut), '--json')
    assert p.returncode == 0
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and 'warning' in lines[0] and 'Traceback' not in p.stderr
    out = json.loads(p.stdout)
    assert out['truncated'] is True
    assert 0.4 * run.n < out['topics']['state']['count'] < run.n
    assert out['cost'] > 0 and out['command_latency_ms_p50'] is not None


def test_progress_bar_on_request(mcap_bag: Path) -> None:
    p = cli('analyze', str(mcap_bag), '--json', '--progress')
    assert p.returncode == 0
    assert 'analysing [' in p.stderr and '100.0%' in p.stderr
    assert json.loads(p.stdout)['topics']['state']['count'] > 0
