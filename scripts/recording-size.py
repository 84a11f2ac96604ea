"""The simulator's default bag per hour of each shipped config, from the message sizes.

Serialises one message of each recorded topic as the nodes send it with the config's
parameters and the defaults (a state, a command and its covariance per plant step, a plan
and a policy per replan of which the simulator records one in ``record_plans_every``,
``robot_markers`` at their rate for a URDF task), adds MCAP's per-message cost (a 31-byte
message record and a 16-byte message-index entry) and multiplies by the rates. The
``/diagnostics`` rate and size are given (``--diagnostics-bytes-per-s``, the default from a
recorded run: two statuses a second of about 1.3 kB). The figure is before compression
(zstd chunks); docs/results/recording.md compares it with recorded bags.

    PYTHONPATH=. python scripts/recording-size.py [--record-plans-every N]
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import tempfile
from dataclasses import replace

import numpy as np
import yaml
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

from i2c_ros import tasks
from i2c_ros.bag.writer import McapRecorder
from i2c_ros.planner.policy_steps import steps_to_send
from i2c_ros.ros import parameters, simulator_parameters
from i2c_ros.ros.conversions import (
    command_to_msg,
    covariance_to_msg,
    plan_to_msg,
    policy_to_msg,
    state_to_msg,
)
from i2c_ros.ros.markers import arm_markers
from i2c_ros.ros.serialization import serialize
from i2c_ros.ros.simulator_record import has_robot
from i2c_ros.wire import names
from i2c_ros.wire.policy_message import PolicyMessage, decode_msg, encode

ROOT = pathlib.Path(__file__).resolve().parents[1]
MCAP_PER_MESSAGE = 31 + 16
STAMP = 1_700_000_000 * 10 ** 9
CONFIGS = ('pendulum', 'cartpole', 'double_pendulum', 'ur5_reach', 'ur5_reach_limited')
TOPICS = ('state', 'command', 'command_covariance', 'plan', 'policy', 'robot_markers',
          '/diagnostics')


def _policy(task: tasks.Task, steps: int, expert: bool, dtype: str) -> PolicyMessage:
    rng = np.random.default_rng(0)
    nx, nu = task.nx, task.nu
    eye = np.broadcast_to(np.eye(nu), (steps, nu, nu))
    gate = {'expert': True, 'threshold': 9.0, 'gate_mean': rng.normal(size=(steps, nx)),
            'gate_inv': np.broadcast_to(np.eye(nx), (steps, nx, nx))} if expert else {}
    return PolicyMessage(
        origin_ns=STAMP, dt_ns=round(task.dt * 1e9), k=rng.normal(size=(steps, nu)),
        K=rng.normal(size=(steps, nu, nx)), mx=rng.normal(size=(steps, nx)), Sigma=eye,
        mu=rng.normal(size=(steps, nu)), Su=eye, u_min=task.u_min, u_max=task.u_max,
        dtype=dtype, **gate)


def rows(name: str, every: int, diagnostics: float, policy_steps: int, policy_dtype: str
         ) -> list[tuple[str, float, int]]:
    """(topic, messages per second, bytes per message) of the config ``name``."""
    config = yaml.safe_load((ROOT / 'config' / f'{name}.yaml').read_text())
    planner = config['planner_node']['ros__parameters']
    args = dict(yaml.safe_load(str(planner.get('task_args') or '{}')) or {})
    args['horizon'] = planner.get('horizon', args.get('horizon'))
    task = tasks.make(planner['task'], {k: v for k, v in args.items() if v is not None})
    defaults = parameters.BY_NAME
    rate = float(planner['replan_rate'])
    steps = steps_to_send(policy_steps, 1 / rate, task.dt)
    expert = bool(planner.get('expert_execution', True))
    x, u = np.asarray(task.x0, dtype=float), np.zeros(task.nu)
    H = task.horizon
    states = np.tile(x, (H + 1, 1))
    out = [('state', 1 / task.dt, len(serialize(state_to_msg(task, x, STAMP)))),
           ('command', 1 / task.dt, len(serialize(command_to_msg(task, u, STAMP)))),
           ('command_covariance', 1 / task.dt,
            len(serialize(covariance_to_msg(np.eye(task.nu))))),
           ('plan', rate / every, len(serialize(plan_to_msg(
               task, states, np.zeros((H, task.nu)), STAMP,
               max_points=int(planner.get('plan_points', defaults['plan_points'].default)))))),
           ('policy', rate / every, len(serialize(policy_to_msg(encode(_policy(
               task, min(steps or H, H), expert, policy_dtype))))))]
    if has_robot(task):
        markers_rate = simulator_parameters.BY_NAME['robot_markers_rate'].default
        out.append(('robot_markers', markers_rate,
                    len(serialize(arm_markers(task, x, STAMP)))))
    out.append(('/diagnostics', 2.0, int(diagnostics / 2.0)))
    return out


def rewrite(path: str, every: int, dtype: str) -> None:
    """Write the bag at ``path`` again with the default recording; print both sizes."""
    out = pathlib.Path(tempfile.mkdtemp()) / 'rewritten.mcap'
    with open(path, 'rb') as f:
        reader = make_reader(f)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        planner = {k: json.loads(v) for k, v in meta['i2c_ros.planner_parameters'].items()}
        rate = float(planner['replan_rate'])
        seen: dict[str, int] = {}
        with McapRecorder(out) as rec:
            for schema, channel, m in reader.iter_messages(log_time_order=False):
                topic, data = channel.topic, m.data
                if topic.endswith(('/plan', '/policy')):
                    seen[topic] = seen.get(topic, 0) + 1
                    if (seen[topic] - 1) % every:
                        continue
                if topic.endswith('/policy'):
                    policy = decode_msg(deserialize_message(data, Float64MultiArray))
                    steps = steps_to_send(-1, 1 / rate, policy.dt_ns * 1e-9)
                    cut = {n: a[:steps] for n, a in policy.arrays().items()}
                    if dtype == 'float32':
                        cut = {n: a.astype(np.float32).astype(float) for n, a in cut.items()}
                    data = serialize(policy_to_msg(encode(replace(policy, dtype=dtype,
                                                                  **cut))))
                if not rec.has_topic(topic):
                    rec.add_topic(topic, schema.name)
                rec.write(topic, data, m.log_time, m.publish_time, m.sequence)
    print(f'{path}: {os.path.getsize(path)} bytes; rewritten with the default recording '
          f'({every}, {dtype}): {os.path.getsize(out)} bytes ({out})')


def main() -> None:
    """Print the table (or, with ``--rewrite``, the sizes of a bag written again)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--record-plans-every', type=int, default=simulator_parameters.BY_NAME[
        names.RECORD_PLANS_EVERY].default)
    parser.add_argument('--diagnostics-bytes-per-s', type=float, default=2600.0)
    parser.add_argument('--policy-steps', type=int,
                        default=parameters.BY_NAME['policy_steps'].default)
    parser.add_argument('--policy-dtype', default=parameters.BY_NAME['policy_dtype'].default)
    parser.add_argument('--rewrite', metavar='BAG', help='instead: write a recorded bag again '
                        'as the defaults record it (one plan and policy in N, each policy '
                        'cut to its default steps and dtype) and print both sizes')
    args = parser.parse_args()
    if args.rewrite:
        rewrite(args.rewrite, args.record_plans_every, args.policy_dtype)
        return
    print(f'| config | {" | ".join(TOPICS)} | MB/h |')
    for name in CONFIGS:
        found = {t: (r, b) for t, r, b in rows(name, args.record_plans_every,
                                                args.diagnostics_bytes_per_s,
                                                args.policy_steps, args.policy_dtype)}
        total = sum(r * (b + MCAP_PER_MESSAGE) for r, b in found.values()) * 3600 / 1e6
        cells = [f'{r:.3g}/s x {b} B' if t in found else '-' for t in TOPICS
                 for r, b in [found.get(t, (0, 0))]]
        print(f'| {name} | {" | ".join(cells)} | {total:.0f} |')


if __name__ == '__main__':
    main()
