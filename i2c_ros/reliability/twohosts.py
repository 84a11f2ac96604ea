"""Two hosts over a lossy link: the planner and the simulator in two network namespaces.

The namespaces and their link: :mod:`i2c_ros.reliability.netns`. Discovery: the nodes get
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (the private graph's
``LOCALHOST`` would never leave a namespace) on the harness's locked domain id; each
namespace is its own network, so no other process of the machine is on it. For each link
condition (no loss; 1, 5 and 20 % loss each way; a ``tbf`` rate limit, whose queue adds
delay when the link is busy; added delay with ``netem`` only where the kernel has it) one
closed loop runs ``duration_s`` seconds, and from its bag: upright at the end, time to
upright, cost, the command age at the simulator (round trip: a command's log time minus
the stamp of the state it answers), the share of states answered, the longest time
without an answered state, and whether both nodes ran to a clean exit (no crash).
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from i2c_ros.analysis.scan import scan
from i2c_ros.commands import CommandError
from i2c_ros.evaluation.machine import load_text
from i2c_ros.reliability.bagscan import answered_gap_s, running_cost, upright_at_end, upright_from
from i2c_ros.reliability.loop import Loop, Progress, tracebacks
from i2c_ros.reliability.netns import NetError, TwoHosts, ensure_nft, missing_requirement, run

RELIABLE_COMMAND = ('qos_overrides./command.subscription.reliability:=reliable',
                    'qos_overrides./command.subscription.depth:=10')
"""The simulator's ``command`` subscription reliable (its default is best effort, keep last
1), for comparison: a lost command is repaired, and the later ones wait behind it
(reliable delivery is in order)."""
Condition = tuple[str, int, 'str | None', tuple[str, ...]]
CONDITIONS: tuple[Condition, ...] = (
    ('no loss', 0, None, ()), ('1 % loss', 1, None, ()), ('5 % loss', 5, None, ()),
    ('20 % loss', 20, None, ()), ('5 % loss, reliable command', 5, None, RELIABLE_COMMAND),
    ('20 % loss, reliable command', 20, None, RELIABLE_COMMAND),
    ('tbf 1 Mbit/s', 0, '1mbit', ()))
"""(label, loss % each way, tbf rate, simulator parameters) of each link condition."""
DISCOVERY_ENV = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}


def link_figures(bag: Path, task: str) -> dict[str, Any]:
    """Closed-loop figures of one condition's bag (module docstring)."""
    s = scan(bag, task)
    trip = s.round_trip_ms()
    answered = np.isin(s.state_stamp, s.command_stamp)
    start = int(s.state_log[0]) if s.state_log.size else 0
    return {
        'upright_at_end': upright_at_end(s),
        'time_to_upright_s': upright_from(s, start),
        'cost': running_cost(s),
        'command_age_ms_p50': float(np.percentile(trip, 50)) if trip.size else None,
        'command_age_ms_p99': float(np.percentile(trip, 99)) if trip.size else None,
        'command_age_ms_max': float(trip.max()) if trip.size else None,
        'states': int(s.state_log.size),
        'states_answered': float(answered.mean()) if answered.size else 0.0,
        'control_lost_s': answered_gap_s(s),
        'non_finite_commands': s.non_finite_commands(),
    }


def run_condition(net: TwoHosts, label: str, work_dir: Path, domain_id: int, task: str,
                  duration_s: float, sim_params: tuple[str, ...] = ()) -> dict[str, Any]:
    """One closed loop across the link as it is now shaped; its figures."""
    slug = label.replace(' ', '').replace('%', 'pc').replace('/', '')
    loop = Loop(task, domain_id, work_dir / f'logs-{slug}', env=DISCOVERY_ENV,
                prefix={'planner_node': net.prefix('a'), 'simulator_node': net.prefix('b')})
    bag = work_dir / f'twohosts-{slug}.mcap'
    started = time.monotonic()
    error = ''
    try:
        planner = loop.start_planner()
        sim = loop.start_simulator(bag, sim_params)
        discovered = time.monotonic() - started
        time.sleep(duration_s)
        loop.check_alive(planner, sim)
    except CommandError as err:
        error, discovered = str(err), float('nan')
    finally:
        codes = loop.close()
    result: dict[str, Any] = {'condition': label, 'start_to_stepping_s': discovered,
                              'exit_codes': codes, 'tracebacks': tracebacks(loop.logs()),
                              'error': error}
    if bag.exists():
        result.update(link_figures(bag, task))
    result['crash'] = bool(error) or any(c != 0 for c in codes.values())
    return result


def run_twohosts(work_dir: Path, domain_id: int, task: str = 'pendulum',
                 duration_s: float = 20.0, conditions: tuple[Condition, ...] = CONDITIONS,
                 quiet: bool = False) -> dict[str, Any]:
    """Every link condition in turn (module docstring); skipped parts say why."""
    say = Progress('twohosts', quiet)
    out: dict[str, Any] = {'task': task, 'duration_s': duration_s, 'skipped': [],
                           'runs': [], 'load_average': [load_text()],
                           'discovery_env': DISCOVERY_ENV}
    reason = missing_requirement()
    if reason:
        out['skipped'].append(f'everything: {reason}')
        say(f'skipped: {reason}')
        return out
    nft, nft_note = ensure_nft()
    out['nft'] = nft_note
    say(nft_note)
    tag = os.getpid()
    try:
        with TwoHosts(tag) as net:
            netem = net.netem_available()
            out['delay'] = ('netem present' if netem is None else
                            f'added delay skipped: tc netem: "{netem}" (tbf shapes the rate, '
                            'it cannot add a fixed delay)')
            runs = list(conditions)
            if netem is None:
                runs.append(('50 ms delay each way', 0, None, ()))
            for label, loss, rate, sim_params in runs:
                if loss and nft is None:
                    out['skipped'].append(f'{label}: no nft')
                    continue
                if nft:
                    net.set_loss(nft, loss)
                net.set_rate(rate)
                if label.endswith('delay each way'):
                    net.set_delay(50.0)
                say(f'{label}: planner on {net.ns["a"]}, simulator on {net.ns["b"]}, '
                    f'{duration_s:.0f} s')
                result = run_condition(net, label, work_dir, domain_id, task, duration_s,
                                       sim_params)
                out['runs'].append(result)
                say(f"{label}: upright {result.get('upright_at_end')}, command age p99 "
                    f"{result.get('command_age_ms_p99')} ms, crash {result['crash']}")
    except NetError as err:
        out['skipped'].append(f'the rest: {err}')
        say(f'stopped: {err}')
    out['load_average'].append(load_text())
    out['namespaces_left'] = [line for line in run(['ip', 'netns', 'list']).stdout.splitlines()
                              if line.split(' ')[0].endswith(f'-{tag}')]
    return out


__all__ = ['CONDITIONS', 'link_figures', 'run_condition', 'run_twohosts']
