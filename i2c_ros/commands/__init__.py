"""Sub-commands of ``i2c-ros`` (see :mod:`i2c_ros.commands.dispatch`)."""
from __future__ import annotations

import argparse

TASK_HELP = 'a built-in (pendulum, cartpole, ...), an installed task plugin or ' \
    'package.module:factory'


def add_task_arguments(parser: argparse.ArgumentParser, default: str | None,
                       default_text: str) -> None:
    """``--task`` and ``--task-args`` (:mod:`i2c_ros.tasks.registry`), the same everywhere."""
    parser.add_argument('--task', default=default, metavar='TASK',
                        help=f'{TASK_HELP} (default: {default_text})')
    parser.add_argument('--task-args', default='', metavar='YAML',
                        help="keyword arguments of the task factory as JSON or YAML, e.g. "
                        "'{horizon: 80}' (each checked against the factory's annotation)")


class CommandError(Exception):
    """A user-facing error: printed as one line, exit code 2."""
