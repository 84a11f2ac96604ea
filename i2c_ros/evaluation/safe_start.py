"""How a recorded run started: from the robot's state, within the limits (the safe start).

``python -m i2c_ros.evaluation.safe_start BAG TASK`` reads a demo's bag
(:func:`~i2c_ros.analysis.scan.scan`) and prints one JSON object:

- ``first_state``: the plant's first recorded state, and ``first_plan_from_state``: the
  stamp of the first plan (the state it was solved from) and whether that state is a
  recorded state, ``first_plan_state_error``: the largest difference between the first
  plan's first point and that recorded state (0 when the plan starts at it);
- ``commands_before_first_plan``: commands answering a state older than the first plan's
  (``start_output none``: 0), and ``first_command_answers``: whether the first command's stamp is a
  recorded state's;
- ``max_command_over_limit``: the largest ``|u| / u_max`` over every recorded command
  (1 at the limit; the simulator clips beyond it, so a value above 1 is a command past it);
- ``distance_from_task_start_rad``: the largest joint difference of the first state from
  the task's ``x0``.
"""
from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np

from i2c_ros.analysis.scan import Scan, scan
from i2c_ros.bag.reader import BagError, open_bag
from i2c_ros.wire import names
from i2c_ros.wire.decode import plan_states_from_msg


def _first_plan_states(path: str, task: Any) -> np.ndarray | None:
    reader = open_bag(path)
    plans = [t for t in reader.topics() if t.endswith('/' + names.PLAN_TOPIC)]
    for m in reader.messages(plans):
        return plan_states_from_msg(task, m.message)
    return None


def safe_start(path: str, task_name: str) -> dict[str, Any]:
    """The figures of the module docstring for the bag at ``path``."""
    s = scan(path, task_name)
    if not s.states.size or not s.plan_stamp:
        raise ValueError(f'{path}: no states or no plan recorded')
    return start_figures(s, _first_plan_states(path, s.task))


def start_figures(s: Scan, planned: np.ndarray | None) -> dict[str, Any]:
    """The figures of a scan whose first plan's states are ``planned`` (module docstring)."""
    task = s.task
    first_plan = s.plan_stamp[0]
    hit = np.flatnonzero(s.state_stamp == first_plan)
    state_error = None
    if hit.size and planned is not None:
        state_error = float(np.max(np.abs(planned[0] - s.states[hit[0]])))
    u_max = np.maximum(np.abs(task.u_min), np.abs(task.u_max))
    finite = s.commands[np.all(np.isfinite(s.commands), axis=1)] if s.commands.size else \
        s.commands
    n = len(task.joint_names)
    return {
        'first_state': [float(v) for v in s.states[0]],
        'distance_from_task_start_rad': float(np.max(np.abs(s.states[0][:n] - task.x0[:n]))),
        'first_plan_from_state': bool(hit.size), 'first_plan_state_error': state_error,
        'commands_before_first_plan': int(np.sum(s.command_stamp < first_plan)),
        'first_command_answers': bool(s.command_stamp.size and
                                      np.isin(s.command_stamp[0], s.state_stamp)),
        'max_command_over_limit': float(np.max(np.abs(finite) / u_max)) if finite.size
        else None}


def main(argv: list[str] | None = None) -> int:
    """Print :func:`safe_start` of ``BAG TASK`` as JSON; exit 2 with one line on bad input."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print('usage: python -m i2c_ros.evaluation.safe_start BAG TASK', file=sys.stderr)
        return 2
    try:
        print(json.dumps(safe_start(args[0], args[1]), indent=1))
    except (BagError, OSError, ValueError) as error:
        print(f'safe_start: error: {error}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
