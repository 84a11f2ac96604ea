"""The closed loop as processes for the harness: start, watch, fault and stop the nodes.

:class:`Loop` starts ``planner_node`` and ``simulator_node`` (the shipped parameter file of
the task; the command lines and environment of :mod:`i2c_ros.ros.bringup`, as the demo and
the launch file start them) on one private ROS domain, optionally each inside a network
namespace (a command prefix such as ``ip netns exec NS``), and sends them signals.
:func:`rss_mb` reads a process's resident memory from ``/proc``; :class:`Progress` prints
the harness's progress lines.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from i2c_ros.commands import CommandError
from i2c_ros.ros import bringup
from i2c_ros.ros.processes import ChildError, ChildProcesses
from i2c_ros.ros.share import config_path

READY_TIMEOUT_S = 300.0
STOP_SEQUENCE = ((signal.SIGINT, 20.0), (signal.SIGKILL, 5.0))


class Progress:
    """Progress lines on stderr: ``[part mm:ss] text`` (elapsed since construction)."""

    def __init__(self, part: str, quiet: bool = False) -> None:
        self.part, self.quiet = part, quiet
        self.start = time.monotonic()

    def __call__(self, text: str) -> None:
        """Print one line (unless quiet)."""
        if not self.quiet:
            elapsed = int(time.monotonic() - self.start)
            print(f'[{self.part} {elapsed // 60:02d}:{elapsed % 60:02d}] {text}',
                  file=sys.stderr, flush=True)


def rss_mb(pid: int) -> float | None:
    """Resident memory of process ``pid`` in MiB (``VmRSS``), ``None`` once it is gone."""
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


class Loop:
    """Planner and simulator processes of ``task`` on ``domain_id`` (module docstring).

    ``env`` adds to the nodes' environment (the private graph of
    :func:`i2c_ros.ros.bringup.environment` by default); ``prefix`` maps a node name to a
    command prefix (a network namespace).
    """

    def __init__(self, task: str, domain_id: int, log_dir: Path,
                 env: Mapping[str, str] | None = None,
                 prefix: Mapping[str, Sequence[str]] | None = None) -> None:
        self.task = task
        self.config = config_path(task)
        self.planner, self.simulator = bringup.node_specs(task, self.config)
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        base = bringup.environment(domain_id)
        here = str(Path(__file__).resolve().parents[2])  # the nodes import this i2c_ros
        base['PYTHONPATH'] = os.pathsep.join(p for p in (here, base.get('PYTHONPATH')) if p)
        self.children = ChildProcesses(self.log_dir, env={**base, **(env or {})},
                                       stop_sequence=STOP_SEQUENCE)
        self.prefix = dict(prefix or {})
        self._count: dict[str, int] = {}

    def _name(self, node: str) -> str:
        n = self._count[node] = self._count.get(node, 0) + 1
        return node if n == 1 else f'{node}-{n}'

    def _start(self, spec: bringup.NodeSpec, params: Sequence[str], wait: bool
               ) -> subprocess.Popen[bytes]:
        """Start ``spec`` with the ``NAME:=VALUE`` overrides ``params``.

        With ``wait``, return once it is up (a node that exits first:
        :class:`CommandError`).
        """
        proc = bringup.start(self.children, spec, params, prefix=self.prefix.get(spec.name, ()),
                             log_name=self._name(spec.name))
        if wait:
            try:
                bringup.wait_until_ready(self.children, proc, spec, READY_TIMEOUT_S)
            except ChildError as err:
                raise CommandError(str(err)) from None
        return proc

    def start_planner(self, params: Sequence[str] = (), wait: bool = True
                      ) -> subprocess.Popen[bytes]:
        """Start a planner; with ``wait``, return once it is active (it warmed up)."""
        return self._start(self.planner, params, wait)

    def start_simulator(self, bag: Path | None, params: Sequence[str] = (),
                        wait_for_planner: bool = True) -> subprocess.Popen[bytes]:
        """Start a simulator recording to ``bag`` (``None``: not recording).

        With ``wait_for_planner``, return once it steps with a planner.
        """
        spec = self.simulator.with_parameters(bag_path=str(bag or ''),
                                              wait_for_planner=wait_for_planner)
        return self._start(spec, params, wait_for_planner)

    def check_alive(self, *procs: subprocess.Popen[bytes]) -> None:
        """Raise :class:`CommandError` (with the log's reason) if one of ``procs`` exited."""
        for proc in procs:
            if proc.poll() is not None:
                log = self.children.log_path(proc)
                raise CommandError(f'{log.stem} exited ({proc.returncode}): '
                                   f'{self.children.tail(proc, 3)}; log: {log}')

    def stop(self, proc: subprocess.Popen[bytes]) -> int | None:
        """Stop ``proc`` cleanly (SIGINT, then SIGKILL); return its exit code."""
        return self.children.stop(proc)

    def log(self, proc: subprocess.Popen[bytes]) -> str:
        """The output of ``proc`` so far."""
        return self.children.log(proc)

    def logs(self) -> dict[str, str]:
        """The output of every node started, by its log name."""
        return {log.stem: log.read_text(errors='replace')
                for _, _, log in self.children.started if log.exists()}

    def close(self) -> dict[str, int | None]:
        """Stop every node still running (the last started first); their exit codes."""
        codes = self.children.stop_all()
        self.children.kill_all()
        return codes


def tracebacks(logs: Mapping[str, str]) -> int:
    """The number of Python tracebacks in the nodes' logs."""
    return sum(text.count('Traceback (most recent call last)') for text in logs.values())


__all__ = ['Loop', 'Progress', 'rss_mb', 'tracebacks']
