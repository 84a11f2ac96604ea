"""The ``i2c-ros`` command line: one sub-command per module of :data:`COMMANDS`.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``. Errors are one readable line on stderr, never a traceback, and the
exit code says which kind:

- 0: done; 1: done, but what it checks failed (``demo``: a node exited non-zero;
  ``reliability``: a check; ``readme --check``: a page is out of date);
- 2: a usage error: a bad option, task, task argument or file (``ValueError``,
  ``FileNotFoundError``, ``CommandError``), ``i2c-ros CMD: error: ...``;
- 3: the solver failed on the task (:class:`~i2c_ros.solver.constants.SolverError`: a
  covariance lost positive definiteness, the posterior became non-finite), ``i2c-ros
  CMD: error: solver failed: ...``, with the stiffest joint where one is the likely cause
  (:mod:`i2c_ros.tasks.stiffness`);
- 130: interrupted (Ctrl-C).
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn

from i2c_ros.commands import CommandError
from i2c_ros.solver.constants import SolverError

COMMANDS = {name: f'i2c_ros.commands.{name}' for name in (
    'solve', 'demo', 'bench', 'table1', 'covariance', 'analyze', 'replay')}
COMMANDS['compare-plant'] = 'i2c_ros.commands.compare_plant'
COMMANDS['reliability'] = 'i2c_ros.reliability.command'
"""Each sub-command's module; ``reliability`` drives the other commands, so it sits above."""
HIDDEN = {'readme': 'i2c_ros.commands.readme'}
"""Commands for maintainers, not listed in ``i2c-ros --help``."""
USAGE_ERROR = 2
SOLVER_FAILED = 3
INTERRUPTED = 130


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (and exit code 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``<prog>: error: <message> (see <prog> --help)`` and exit 2."""
        self.exit(2, f'{self.prog}: error: {message} (see {self.prog} --help)\n')


def build_parser(hidden: bool = False) -> argparse.ArgumentParser:
    """The argument parser with every available sub-command (``hidden``: and :data:`HIDDEN`).

    A hidden command is added only when it is asked for, so that usage errors and
    ``--help`` never list it.
    """
    parser = Parser(
        prog='i2c-ros', description='Input inference for control (i2c) for ROS 2.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for name, path in {**COMMANDS, **(HIDDEN if hidden else {})}.items():
        try:
            module = importlib.import_module(path)
        except ModuleNotFoundError as err:
            if err.name != path:
                raise
            continue
        listed = {'help': module.HELP} if name in COMMANDS else {}
        cmd = sub.add_parser(name, description=module.HELP, **listed)
        module.add_arguments(cmd)
        cmd.set_defaults(run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``i2c-ros``; returns the process exit code."""
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser(hidden=bool(argv) and argv[0] in HIDDEN).parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except SolverError as err:
        print(f'i2c-ros {args.command}: error: solver failed: {one_line(err)}',
              file=sys.stderr)
        return SOLVER_FAILED
    except (CommandError, ValueError, FileNotFoundError, IsADirectoryError) as err:
        print(f'i2c-ros {args.command}: error: {err}', file=sys.stderr)
        return USAGE_ERROR
    except KeyboardInterrupt:
        print(f'i2c-ros {args.command}: interrupted', file=sys.stderr)
        return INTERRUPTED


def one_line(error: BaseException) -> str:
    """The error's message on one line: its lines joined with ``'; '`` (blank ones dropped)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return '; '.join(lines) or type(error).__name__
