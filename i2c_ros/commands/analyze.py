"""``i2c-ros analyze BAG``: closed-loop numbers, plots and an HTML report of a recorded run.

Definitions of every number are in :mod:`i2c_ros.analysis.analyze`. A bag that cannot be read
(missing, empty, not MCAP, corrupt) is a one-line error with exit code 2; a bag cut short
is analysed up to the cut with a warning on stderr.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from i2c_ros.commands import CommandError, add_task_arguments

HELP = 'analyse a recorded run (MCAP bag): cost, time to upright, commands, latency, solve time'
PROGRESS_MIN_BYTES = 20 * 2 ** 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the options of ``analyze``."""
    parser.add_argument('bag', metavar='BAG', help='an .mcap file or a rosbag2 directory')
    parser.add_argument('--json', action='store_true',
                        help='print one JSON object instead of the text summary')
    parser.add_argument('--plots', metavar='DIR', help='write the figures as PNG files in DIR')
    parser.add_argument('--report', metavar='PATH',
                        help='write a self-contained HTML report to PATH')
    parser.add_argument('--animation', action=argparse.BooleanOptionalAction, default=True,
                        help='with --report: write an animation of the run (a GIF named '
                             'after the bag) next to the report and show it in the report '
                             '(default: on)')
    parser.add_argument('--render', action='store_true',
                        help="draw the animation's frames with MuJoCo's offscreen renderer "
                             '(MUJOCO_GL=egl or osmesa); where it cannot render, one line '
                             'says why and the frames are drawn as without it')
    add_task_arguments(parser, None, "the bag's recorded task, else from the states' joints")
    parser.add_argument('--dt', type=float, metavar='SECONDS',
                        help="the task's step for the cost (default: recorded planner "
                             "parameter dt, else the task's)")
    parser.add_argument('--progress', action=argparse.BooleanOptionalAction, default=None,
                        help='show a progress bar on stderr (default: on a terminal, for '
                             'bags over 20 MiB)')


class ProgressBar:
    """A one-line progress bar on a stream, redrawn at most ten times a second."""

    def __init__(self, stream: IO[str], label: str = 'reading', width: int = 30) -> None:
        self.stream = stream
        self.label = label
        self.width = width
        self._last = 0.0
        self._shown = False

    def __call__(self, done: int, total: int) -> None:
        """Redraw for ``done`` of ``total`` bytes."""
        now = time.monotonic()
        if done < total and now - self._last < 0.1:
            return
        self._last = now
        frac = min(1.0, done / total) if total else 1.0
        filled = int(round(frac * self.width))
        bar = '#' * filled + '.' * (self.width - filled)
        self.stream.write(f'\r{self.label} [{bar}] {frac * 100:5.1f}% '
                          f'{done / 2 ** 20:.1f}/{total / 2 ** 20:.1f} MiB')
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        """End the line if anything was drawn."""
        if self._shown:
            self.stream.write('\n')
            self.stream.flush()
            self._shown = False


def emit(text: str) -> None:
    """Print ``text`` on stdout; a closed pipe (``| head``) ends the output quietly."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def _warn(text: str) -> None:
    print(f'i2c-ros analyze: warning: {text}', file=sys.stderr)


def _fmt(value: Any, unit: str = '', digits: int = 4) -> str:
    """A number with ``digits`` significant digits and its unit; a vector as ``(a, b)``."""
    if value is None:
        return 'n/a'
    if isinstance(value, list):
        inner = ', '.join(_fmt(v, '', digits) for v in value)
        return (inner if len(value) == 1 else f'({inner})') + (f' {unit}' if unit else '')
    if isinstance(value, float):
        text = f'{value:,.0f}' if abs(value) >= 10 ** digits else f'{value:.{digits}g}'
        return text + (f' {unit}' if unit else '')
    return f'{value}' + (f' {unit}' if unit else '')


def _percent(fraction: Any) -> str:
    return 'n/a' if fraction is None else f'{100 * fraction:.1f} %'


LATENCY_LABELS = {
    'command_latency_ms': 'command latency (planner: state received -> command published)',
    'round_trip_ms': 'round trip (simulator: state published -> command received)',
}
"""The two latencies by key prefix, as demo, analyze and the report name them."""


def plant_text(plant: dict[str, Any]) -> str:
    """The text summary's plant: ``builtin ...`` or ``mujoco 4.0.0, 5 x 0.002 s steps, ...``."""
    if plant.get('engine', 'builtin') == 'builtin':
        return 'builtin (the task\'s own dynamics)'
    digest = str(plant.get('model_sha256') or '')
    return (f"{plant['engine']} {plant.get('version', '?')}, {plant.get('substeps', '?')} x "
            f"{_fmt(plant.get('timestep'), 's')} steps, {plant.get('integrator', '?')}"
            + (f', model sha256 {digest[:12]}...' if digest else ''))


def text_summary(summary: dict[str, Any]) -> str:
    """Return the human-readable summary printed without ``--json``."""
    from i2c_ros.analysis.goal_track import goal_lines
    from i2c_ros.analysis.limit_track import limit_lines

    s = summary
    lines = [f"bag: {s['bag']}" + ('  (truncated)' if s['truncated'] else ''),
             f"task: {_fmt(s['task'])}  dt: {_fmt(s['dt_s'], 's')}  "
             f"duration: {_fmt(s['duration_s'], 's')}  messages: {s['message_count']}",
             f"plant: {plant_text(s.get('plant') or {})}",
             'topics:']
    for name, t in s['topics'].items():
        lines.append(f"  {name:<24} {t['count']:>8}  {_fmt(t['rate_hz'], 'Hz')}  {t['type']}")
    lines += [
        f"cost J: {_fmt(s['cost'], digits=5)} over {_fmt(s['cost_steps'])} steps",
        *([f"time to upright: {_fmt(s['time_to_upright_s'], 's')}"]
          if s.get('upright_defined') else []),
        f"commands: {s['command_count']}  mean {_fmt(s['command_mean'])}  "
        f"std {_fmt(s['command_std'])}  min {_fmt(s['command_min'])}  "
        f"max {_fmt(s['command_max'])}  at a limit {_percent(s['saturation_fraction'])}",
        *(f"{label}: p50 {_fmt(s[key + '_p50'], 'ms', 3)}  p99 {_fmt(s[key + '_p99'], 'ms', 3)}"
          for key, label in LATENCY_LABELS.items()),
        f"solve time: p50 {_fmt(s['solve_ms_p50'], 'ms')}  p99 {_fmt(s['solve_ms_p99'], 'ms')}"
        f"  max {_fmt(s['solve_ms_max'], 'ms')}",
        f"alpha (last): {_fmt(s['alpha_last'])}  gate inside: "
        f"{_percent(s['gate_inside_fraction'])} of replans  replans: {_fmt(s['replans'])}  "
        f"overruns: {_fmt(s['overruns'])}  rejected states: {_fmt(s['rejected_states'])}",
    ]
    lines += goal_lines(s)
    lines += limit_lines(s)
    if s.get('policy_count'):
        sim = s.get('simulator_status') or {}
        lines.append(
            f"policy: {s['policy_count']} messages  latency p50 "
            f"{_fmt(s['policy_latency_ms_p50'], 'ms')}  p99 "
            f"{_fmt(s['policy_latency_ms_p99'], 'ms')}  applied inputs: "
            f"{s['applied_input_count']}" + (f"  execution p50 {_fmt(sim['policy_step_us'])} us"
                                             if 'policy_step_us' in sim else ''))
    return '\n'.join(lines)


def _animation(analysis: Any, report: str, render: bool,
               warn: Callable[[str], None]) -> tuple[Path | None, bytes | None]:
    """The run's animation next to the report (:func:`~i2c_ros.analysis.animation.write_beside`)."""
    from i2c_ros.analysis.animation import write_beside

    return write_beside(analysis, Path(report).parent, render, warn)


def run(args: argparse.Namespace) -> int:
    """Analyse the bag and print, plot and report as asked."""
    from i2c_ros.analysis.analyze import analyze_bag
    from i2c_ros.bag.reader import BagError, bag_files

    show = args.progress
    if show is None:
        try:
            size = sum(f.stat().st_size for f in bag_files(args.bag))
        except (BagError, OSError):
            size = 0
        show = sys.stderr.isatty() and size >= PROGRESS_MIN_BYTES
    bar = ProgressBar(sys.stderr, label='analysing') if show else None

    def warn(text: str) -> None:
        if bar is not None:
            bar.close()
        _warn(text)

    try:
        analysis = analyze_bag(args.bag, task_name=args.task, task_args=args.task_args,
                               dt=args.dt, warn=warn, progress=bar)
    except BagError as err:
        raise CommandError(str(err)) from None
    finally:
        if bar is not None:
            bar.close()
    pngs, gif_path = None, None
    if args.plots or args.report:
        from i2c_ros.analysis.plots import render, write_plots

        pngs = render(analysis)
        if args.plots:
            write_plots(analysis, args.plots, pngs)
        if args.report:
            from i2c_ros.analysis.report import write_report

            gif_path, gif = (_animation(analysis, args.report, args.render, warn)
                             if args.animation else (None, None))
            write_report(analysis, args.report, pngs, gif)
    lines = [analysis.to_json()] if args.json else [text_summary(analysis.summary)]
    if not args.json:
        lines += [f'plots: {args.plots}'] if args.plots else []
        lines += [f'report: {args.report}'] if args.report else []
        lines += [f'animation: {gif_path}'] if gif_path else []
    emit('\n'.join(lines))
    return 0
