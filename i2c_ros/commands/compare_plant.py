"""``i2c-ros compare-plant``: the planner's one-step error against the MuJoCo plant.

A thin front of :func:`i2c_ros.engines.agreement.one_step_error` (median and 99th
percentile per state dimension over random states and inputs within limits).
"""
from __future__ import annotations

import argparse
import json

from i2c_ros.commands import TASK_HELP

HELP = ("the planner's one-step prediction error against MuJoCo (median and p99 per state "
        "dimension, random states and inputs within limits)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``compare-plant``."""
    parser.add_argument('task', metavar='TASK', help=TASK_HELP)
    parser.add_argument('--task-args', default='', metavar='YAML',
                        help='keyword arguments of the task factory as JSON or YAML')
    parser.add_argument('--samples', type=int, default=1000, help='random states and inputs')
    parser.add_argument('--seed', type=int, default=0, help='seed of the draws')
    parser.add_argument('--speed', type=float, default=None,
                        help='largest joint speed drawn (rad/s or m/s; within the limits; '
                        'default 2)')
    parser.add_argument('--input-scale', type=float, default=1.0,
                        help='fraction of the input range drawn, about its middle')
    parser.add_argument('--timestep', type=float, default=None,
                        help="MuJoCo's step (s; must divide the task's dt; default: the "
                        'largest of at most 2 ms)')
    parser.add_argument('--integrator', default='implicitfast',
                        help="MuJoCo's integrator: implicitfast, implicit, euler or rk4")
    parser.add_argument('--mjcf', default=None, metavar='PATH',
                        help="an MJCF file of the task's robot (joints and motors named as "
                        "the task's)")
    parser.add_argument('--json', action='store_true', help='print the result as JSON')


def run(args: argparse.Namespace) -> int:
    """Build the task and its plant, compare, print a table (or JSON)."""
    from i2c_ros import tasks
    from i2c_ros.engines.agreement import DEFAULT_SPEED, one_step_error
    from i2c_ros.engines.mujoco_plant import mujoco_plant

    task = tasks.make(args.task, args.task_args)
    plant = mujoco_plant(task, timestep=args.timestep, integrator_name=args.integrator,
                         noise=False, mjcf=args.mjcf)
    result = one_step_error(task, plant, n=args.samples, seed=args.seed,
                            speed=DEFAULT_SPEED if args.speed is None else args.speed,
                            input_scale=args.input_scale)
    if args.json:
        print(json.dumps(result.summary()))
        return 0
    if plant.note:
        print(plant.note)
    print(f'{task.name} on MuJoCo {plant.version}: {plant.substeps} x {plant.timestep:g} s '
          f'{plant.integrator}, {result.samples} draws; one-step |model - MuJoCo|')
    for name, median, p99 in zip(result.state_names, result.median, result.p99):
        print(f'  {name:<24} median {median:.3e}  p99 {p99:.3e}')
    return 0
