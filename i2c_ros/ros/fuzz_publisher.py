"""The reliability harness's fuzzer: garbled states and random parameter sets over ROS.

``python -m i2c_ros.ros.fuzz_publisher states COUNT SEED RATE`` publishes ``COUNT``
generated ``sensor_msgs/JointState`` on ``state`` at ``RATE`` Hz: names, positions,
velocities and efforts of any length (0-40), names from the task's, random text, empty and
duplicates, values from NaN, +-inf, +-1e308, 5e-324, 0 and normal numbers, stamps from 0,
now, the future (ms to centuries), the past, another clock (seconds since 0), the largest
and negative seconds and out-of-range nanoseconds.

``... params COUNT SEED`` sends ``COUNT`` random parameter sets (1-4 parameters each) to
``planner_node`` and ``simulator_node`` through their parameter services: known names (by
``list_parameters``/``describe_parameters``) and unknown ones, every parameter type,
values out of range, non-finite, huge, empty, long and unicode, and values in range
(capped at a few times the default for the ones that set the amount of work: horizon and
iterations, rates, noise). It then sets every changed parameter back to its value at
start. Each line of output is one JSON object; the last is the summary (counts by
outcome; ``timeouts``: service calls not answered within 5 s).

``... goals COUNT SEED RATE TASK`` publishes ``COUNT`` bad goals for the URDF task ``TASK``
on ``goal_pose`` and ``goal_joints`` at ``RATE`` Hz, the kinds of
:mod:`i2c_ros.ros.goal_fuzz` in turn (counts by kind in the summary); ``... goal TASK X Y
Z`` publishes one good point goal (the URDF's root frame) and waits until it is delivered.
"""
from __future__ import annotations

import json
import math
import random
import sys
import time
from typing import Any

import rclpy
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    GetParameterTypes,
    ListParameters,
    SetParameters,
)
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState

from i2c_ros import tasks
from i2c_ros.planner.goals import pose_goal
from i2c_ros.ros.conversions import ns_to_stamp
from i2c_ros.ros.goal_fuzz import bad_goal, kinds_for
from i2c_ros.ros.goal_publisher import goal_to_msg
from i2c_ros.ros.qos import STATE_QOS, reliable
from i2c_ros.tasks.robots.kinematics import Arm
from i2c_ros.wire import names

CALL_TIMEOUT_S = 5.0
PLANNER_NODE = 'planner_node'
GOAL_FUZZ_QOS = reliable(10)
"""The goal publishers: reliable (as the planner's goal subscriptions), a few deep."""
DISCOVERY_S = 30.0
COSTLY = {'horizon': 4, 'warmup_iterations': 2, 'iterations_per_replan': 2, 'replan_rate': 2,
          'open_loop_iterations': 2, 'process_noise': 10, 'plan_points': 2, 'command_points': 2}
"""Parameters whose in-range values set the amount of work: at most this many times the
default (``horizon`` 0 means the task's: at most 400 steps)."""
NUMBERS = (math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 0.0, -0.0)
JOINTS = ('pendulum', 'cart', 'pole', 'joint1', '')


def _value(rng: random.Random) -> float:
    return rng.choice(NUMBERS) if rng.random() < 0.5 else rng.gauss(0.0, 10.0 ** rng.randint(0, 6))


def _text(rng: random.Random) -> str:
    return rng.choice(['', 'x' * rng.randint(1, 5000), '\u00e9\u4e2d\U0001f600', 'cart',
                       '../../etc/passwd', '%s%n', 'a\x00b', str(rng.random())])


def fuzz_state(rng: random.Random, now_ns: int) -> JointState:
    """One generated state (module docstring)."""
    msg = JointState()
    n = rng.choice([0, 1, 2, 3, rng.randint(0, 40)])
    msg.name = [rng.choice(JOINTS) if rng.random() < 0.7 else _text(rng)[:50]
                for _ in range(n)]
    for field in ('position', 'velocity', 'effort'):
        length = n if rng.random() < 0.6 else rng.randint(0, 40)
        setattr(msg, field, [_value(rng) for _ in range(length)])
    kind = rng.randrange(9)
    stamp = {0: 0, 1: now_ns, 2: now_ns + int(10 ** rng.uniform(6, 18)),
             3: now_ns - int(10 ** rng.uniform(6, 18)), 4: rng.randint(1, 10**10),
             5: (2**31 - 1) * 10**9, 6: -(2**31) * 10**9, 7: rng.randint(0, 2**62),
             8: now_ns}[kind]
    stamp = max(-(2**31) * 10**9, min(stamp, (2**31 - 1) * 10**9))
    msg.header.stamp = ns_to_stamp(stamp) if stamp >= 0 else ns_to_stamp(0)
    if stamp < 0:
        msg.header.stamp.sec = int(stamp // 10**9)
    if kind == 8:
        msg.header.stamp.nanosec = rng.choice([999_999_999, 4_000_000_000,
                                               rng.randint(0, 999_999_999)])
    return msg


def run_states(node: Node, count: int, seed: int, rate: float) -> dict[str, Any]:
    """Publish ``count`` generated states at ``rate`` Hz; return what was sent."""
    rng = random.Random(seed)
    pub = node.create_publisher(JointState, names.STATE_TOPIC, STATE_QOS)
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    sent, period, start = 0, 1.0 / rate, time.monotonic()
    for i in range(count):
        pub.publish(fuzz_state(rng, node.get_clock().now().nanoseconds))
        sent += 1
        pause = start + (i + 1) * period - time.monotonic()
        if pause > 0:
            time.sleep(pause)
    return {'part': 'states', 'sent': sent, 'seconds': time.monotonic() - start,
            'subscribers': pub.get_subscription_count()}


def _call(node: Node, client: Any, request: Any, wait_s: float = CALL_TIMEOUT_S) -> Any:
    if not client.wait_for_service(timeout_sec=wait_s):
        return None
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=CALL_TIMEOUT_S)
    return future.result() if future.done() else None


def _typed(kind: int, rng: random.Random, spec: dict[str, Any] | None) -> ParameterValue:
    """A random value of parameter type ``kind``; half the time within ``spec``'s range."""
    v = ParameterValue(type=kind)
    if kind == ParameterType.PARAMETER_BOOL:
        v.bool_value = rng.random() < 0.5
    elif kind == ParameterType.PARAMETER_INTEGER:
        low, high = (spec or {}).get('int_range') or (-(2**63), 2**63 - 1)
        in_range = spec is not None and rng.random() < 0.5
        v.integer_value = rng.randint(low, high) if in_range else rng.choice(
            [0, -1, max(low - 1, -(2**63)), min(high + 1, 2**63 - 1), 2**63 - 1, -(2**63)])
    elif kind == ParameterType.PARAMETER_DOUBLE:
        low, high = (spec or {}).get('float_range') or (-1e308, 1e308)
        in_range = spec is not None and rng.random() < 0.5
        v.double_value = rng.uniform(low, high) if in_range else rng.choice(
            [*NUMBERS, low - 1.0, high * 2.0 + 1.0])
    elif kind == ParameterType.PARAMETER_STRING:
        v.string_value = _text(rng)
    elif kind == ParameterType.PARAMETER_BYTE_ARRAY:
        v.byte_array_value = [bytes([rng.randrange(256)]) for _ in range(rng.randint(0, 20))]
    elif kind == ParameterType.PARAMETER_BOOL_ARRAY:
        v.bool_array_value = [rng.random() < 0.5 for _ in range(rng.randint(0, 20))]
    elif kind == ParameterType.PARAMETER_INTEGER_ARRAY:
        v.integer_array_value = [rng.randint(-(2**63), 2**63 - 1) for _ in range(rng.randint(0, 9))]
    elif kind == ParameterType.PARAMETER_DOUBLE_ARRAY:
        v.double_array_value = [_value(rng) for _ in range(rng.randint(0, 9))]
    elif kind == ParameterType.PARAMETER_STRING_ARRAY:
        v.string_array_value = [_text(rng)[:30] for _ in range(rng.randint(0, 5))]
    return v


def _specs(node: Node, target: str) -> dict[str, dict[str, Any]]:
    """The parameters of ``target``: type, range and value at start, by name."""
    listed = _call(node, node.create_client(ListParameters, f'{target}/list_parameters'),
                   ListParameters.Request(), DISCOVERY_S)
    found = [] if listed is None else list(listed.result.names)
    described = _call(node, node.create_client(DescribeParameters,
                                               f'{target}/describe_parameters'),
                      DescribeParameters.Request(names=found))
    specs: dict[str, dict[str, Any]] = {}
    if described is None:
        return specs
    types = _call(node, node.create_client(GetParameterTypes,
                                           f'{target}/get_parameter_types'),
                  GetParameterTypes.Request(names=found))
    valued = [name for name, t in zip(found, [] if types is None else types.types, strict=False)
              if t != ParameterType.PARAMETER_NOT_SET]
    values = _call(node, node.create_client(GetParameters, f'{target}/get_parameters'),
                   GetParameters.Request(names=valued))  # a name without a value: no answer
    if values is None:
        return specs
    by_name = dict(zip(valued, values.values, strict=False))
    for d in described.descriptors:
        value = by_name.get(d.name, ParameterValue())
        spec: dict[str, Any] = {'type': d.type, 'read_only': d.read_only, 'value': value}
        if d.integer_range:
            spec['int_range'] = (d.integer_range[0].from_value, d.integer_range[0].to_value)
        if d.floating_point_range:
            spec['float_range'] = (d.floating_point_range[0].from_value,
                                   d.floating_point_range[0].to_value)
        start = value.integer_value or value.double_value or None
        if d.name in COSTLY:
            cap = COSTLY[d.name] * (start or (100 if d.name == 'horizon' else 1))
            for key in ('int_range', 'float_range'):
                if key in spec:
                    spec[key] = (spec[key][0], min(spec[key][1], type(spec[key][1])(cap)))
        specs[d.name] = spec
    return specs


def run_params(node: Node, count: int, seed: int) -> dict[str, Any]:
    """Send ``count`` random parameter sets, then restore; return the outcomes."""
    rng = random.Random(seed)
    targets = [f'/{names.PLANNER_NODE}', f'/{names.SIMULATOR_NODE}']
    specs = {t: _specs(node, t) for t in targets}
    setters = {t: node.create_client(SetParameters, f'{t}/set_parameters') for t in targets}
    out: dict[str, Any] = {'part': 'params', 'sets': 0, 'parameters': 0, 'accepted': 0,
                           'refused': 0, 'timeouts': 0,
                           'known': {t: len(s) for t, s in specs.items()}}
    changed: dict[str, set[str]] = {t: set() for t in targets}
    kinds = list(range(0, 10))  # NOT_SET too
    for _ in range(count):
        target = rng.choice(targets)
        known = sorted(specs[target])
        params = []
        for _ in range(rng.randint(1, 4)):
            name = rng.choice(known) if known and rng.random() < 0.85 else _text(rng)[:40]
            spec = specs[target].get(name)
            kind = spec['type'] if spec and rng.random() < 0.6 else rng.choice(kinds)
            params.append(Parameter(name=name, value=_typed(kind, rng, spec if spec and kind ==
                                                              spec['type'] else None)))
        result = _call(node, setters[target], SetParameters.Request(parameters=params))
        out['sets'] += 1
        out['parameters'] += len(params)
        if result is None:
            out['timeouts'] += 1
            continue
        for p, r in zip(params, result.results, strict=False):
            out['accepted' if r.successful else 'refused'] += 1
            if r.successful:
                changed[target].add(p.name)
    restore = 0
    for target in targets:
        back = [Parameter(name=n, value=specs[target][n]['value'])
                for n in sorted(changed[target]) if n in specs[target]
                and specs[target][n]['value'].type != ParameterType.PARAMETER_NOT_SET]
        if back and _call(node, setters[target], SetParameters.Request(parameters=back)):
            restore += len(back)
    out['restored'] = restore
    out['changed'] = {t: sorted(c) for t, c in changed.items()}
    return out


def _goal_publishers(node: Node) -> dict[str, Any]:
    """Publishers on both goal topics, matched to every subscription of their topics.

    They wait until each has matched every subscription the graph shows on its topic, the
    planner's among them (or :data:`DISCOVERY_S`): a goal published before the planner's
    reader matched would be lost (volatile).
    """
    pubs = {names.GOAL_POSE_TOPIC: node.create_publisher(PoseStamped, names.GOAL_POSE_TOPIC,
                                                         GOAL_FUZZ_QOS),
            names.GOAL_JOINTS_TOPIC: node.create_publisher(JointState, names.GOAL_JOINTS_TOPIC,
                                                           GOAL_FUZZ_QOS)}

    def matched(topic: str) -> bool:
        readers = node.get_subscriptions_info_by_topic(pubs[topic].topic_name)
        planner = any(r.node_name == PLANNER_NODE for r in readers)
        return planner and pubs[topic].get_subscription_count() >= len(readers)

    deadline = time.monotonic() + DISCOVERY_S
    while not all(matched(t) for t in pubs) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    return pubs


def run_goals(node: Node, count: int, seed: int, rate: float, task_name: str
              ) -> dict[str, Any]:
    """Publish ``count`` bad goals at ``rate`` Hz (module docstring); counts by kind."""
    task = tasks.make(task_name)
    kinds = kinds_for(task)
    rng = random.Random(seed)
    pubs = _goal_publishers(node)
    sent: dict[str, int] = {}
    period, start = 1.0 / rate, time.monotonic()
    for i in range(count):
        kind = kinds[i % len(kinds)]
        topic, msg = bad_goal(task, kind, rng, node.get_clock().now().nanoseconds)
        pubs[topic].publish(msg)
        sent[kind] = sent.get(kind, 0) + 1
        pause = start + (i + 1) * period - time.monotonic()
        if pause > 0:
            time.sleep(pause)
    return {'part': 'goals', 'sent': count, 'by_kind': sent,
            'seconds': time.monotonic() - start,
            'subscribers': {t: p.get_subscription_count() for t, p in pubs.items()}}


def run_goal(node: Node, task_name: str, point: list[float]) -> dict[str, Any]:
    """Publish one good point goal in the URDF's root frame (module docstring)."""
    task = tasks.make(task_name)
    arm = task.arm
    pub = _goal_publishers(node)[names.GOAL_POSE_TOPIC]
    goal = pose_goal(point, None, arm.base_frame if isinstance(arm, Arm) else '')
    msg = goal_to_msg(goal, node.get_clock().now().nanoseconds)
    published_ns = time.time_ns()
    pub.publish(msg)
    delivered = pub.wait_for_all_acked(Duration(seconds=5.0))
    return {'part': 'goal', 'position': point, 'published_ns': published_ns,
            'acknowledged': bool(delivered),
            'subscribers': pub.get_subscription_count()}


USAGE = ('usage: fuzz_publisher states COUNT SEED RATE | params COUNT SEED | '
         'goals COUNT SEED RATE TASK | goal TASK X Y Z')
ARITY = {'states': 4, 'params': 3, 'goals': 5, 'goal': 5}


def main(argv: list[str] | None = None) -> int:
    """The parts of the module docstring, by their first argument."""
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] not in ARITY or len(args) < ARITY[args[0]]:
        print(USAGE, file=sys.stderr)
        return 2
    rclpy.init()
    node = rclpy.create_node(f'i2c_fuzzer_{args[0]}')
    try:
        if args[0] == 'states':
            result = run_states(node, int(args[1]), int(args[2]), float(args[3]))
        elif args[0] == 'params':
            result = run_params(node, int(args[1]), int(args[2]))
        elif args[0] == 'goals':
            result = run_goals(node, int(args[1]), int(args[2]), float(args[3]), args[4])
        else:
            result = run_goal(node, args[1], [float(v) for v in args[2:5]])
        print(json.dumps(result), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
