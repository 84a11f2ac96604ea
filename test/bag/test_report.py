"""What the HTML report shows of a run's parameters: the user's, with their meaning."""
from __future__ import annotations

import html
from pathlib import Path

from i2c_ros.analysis.analyze import analyze_bag
from i2c_ros.analysis.report import render_html, user_parameters


def test_report_shows_user_parameters_plant_noise_and_the_task_default(mcap_bag: Path):
    analysis = analyze_bag(mcap_bag)
    s = analysis.summary
    s['planner_parameters'] = {'alpha': 0.0, 'alpha_max': 0.0, 'replan_rate': 20.0,
                               'iterations_per_replan': 5, 'use_sim_time': False,
                               'start_type_description_service': True,
                               'qos_overrides./state.subscription.depth': 5}
    s['simulator_parameters'] = {'process_noise': 0.0001, 'seed': 7, 'time_scale': 1.0,
                                 'task': 'pendulum', 'task_dt': 0.05, 'node': '/sim',
                                 'use_sim_time': False}
    page = html.unescape(render_html(analysis, {}))
    for internal in ('start_type_description_service', 'qos_overrides', 'use_sim_time',
                     'task_dt', '>node<'):
        assert internal not in page, internal
    assert '<td>alpha</td><td>0 (the task default)</td><td>0</td>' in page
    assert '<td>alpha_max</td><td><b>0 (none)</b></td><td>1</td>' in page
    assert '<td>iterations_per_replan</td><td><b>5</b></td><td>10</td>' in page
    assert 'Plant process noise (variance scale, times I)</td><td class="num">0.0001' in page
    assert 'Plant noise seed</td><td class="num">7' in page
    assert '"the task default"' in page
    assert user_parameters(s['simulator_parameters']) == {
        'process_noise': 0.0001, 'seed': 7, 'task': 'pendulum', 'time_scale': 1.0}
