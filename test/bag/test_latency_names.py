"""One name per latency, the same value everywhere: demo, analyze (text, JSON), the report.

The planner's command latency (state received -> command published, its last status) and
the bag's round trip (state published -> command received) differ in the synthetic run
(0.5-1.1 ms against 3-69 ms), so a figure shown under the other's name fails here. Before,
``analyze`` called the round trip ``command_latency_ms_*`` while the demo used that name
for the planner's measure.
"""
from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np
import pytest
from bagdata import STATE_DELAY_NS, Run

from i2c_ros import cli
from i2c_ros.analysis.analyze import analyze_bag
from i2c_ros.analysis.report import ROWS, render_html
from i2c_ros.commands import analyze as analyze_command
from i2c_ros.commands import demo, demo_text
from i2c_ros.wire import names

KEYS = (names.COMMAND_LATENCY_MS_P50, names.COMMAND_LATENCY_MS_P99, names.ROUND_TRIP_MS_P50,
        names.ROUND_TRIP_MS_P99)


def test_each_latency_has_one_name_and_one_value(run: Run, mcap_bag: Path, capsys):
    analysis = analyze_bag(mcap_bag)
    s = analysis.summary
    expected = {
        names.COMMAND_LATENCY_MS_P50: np.percentile(run.planner_ms, 50),
        names.COMMAND_LATENCY_MS_P99: np.percentile(run.planner_ms, 99),
        names.ROUND_TRIP_MS_P50: np.percentile(run.latency_ms - STATE_DELAY_NS / 1e6, 50),
        names.ROUND_TRIP_MS_P99: np.percentile(run.latency_ms - STATE_DELAY_NS / 1e6, 99),
    }
    for key, value in expected.items():
        assert s[key] == pytest.approx(value), key
    assert not any('latency' in k and k not in expected and not k.startswith(
        ('command_latency_ms_', 'round_trip_ms_', 'policy_latency_ms_', 'goal_latency_ms_'))
        for k in s)

    summary = demo.summarise('pendulum', 8.0, mcap_bag, analysis)
    shared = set(summary) & set(s)
    assert set(KEYS) <= shared
    for key in shared - {'task'}:
        assert summary[key] == s[key], key
    text = demo_text.format_summary(summary)
    for key, label, fmt in demo_text.LINES:
        if key in KEYS:
            assert f'{label}: {fmt.format(s[key])}' in text

    assert cli.main(['analyze', str(mcap_bag), '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert all(out[key] == pytest.approx(s[key]) for key in KEYS)
    lines = analyze_command.text_summary(s).splitlines()
    for prefix, label in analyze_command.LATENCY_LABELS.items():
        line = next(ln for ln in lines if ln.startswith(label))
        assert f"p50 {s[prefix + '_p50']:.3g} ms" in line, line

    page = html.unescape(render_html(analysis, {}))
    for key in KEYS:
        label = next(label for k, label, _ in ROWS if k == key)
        row = f'<tr><td>{label}</td><td class="num">{s[key]:.4g}</td><td>ms</td></tr>'
        assert row in page, key
