"""The ``i2c-ros`` command line: one sub-command per module of :data:`COMMANDS`.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``. User errors (``ValueError``, ``FileNotFoundError``, ``CommandError``)
print one readable line and exit non-zero, never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn

from i2c_ros.commands import CommandError

COMMANDS = {name: f'i2c_ros.commands.{name}' for name in (
    'solve', 'demo', 'bench', 'table1', 'covariance', 'analyze', 'replay')}
COMMANDS['reliability'] = 'i2c_ros.reliability.command'
"""Each sub-command's module; ``reliability`` drives the other commands, so it sits above."""
HIDDEN = {'readme': 'i2c_ros.commands.readme'}
"""Commands for maintainers, not listed in ``i2c-ros --help``."""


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
    except (CommandError, ValueError, FileNotFoundError, IsADirectoryError) as err:
        print(f'i2c-ros {args.command}: error: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'i2c-ros {args.command}: interrupted', file=sys.stderr)
        return 130
