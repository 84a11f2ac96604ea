"""Synthetic-but-plausible pendulum runs written as MCAP bags by third-party writers.

The run: the pendulum task's own dynamics driven from hanging down by an energy-pumping
swing-up with a PD catch (saturating at +-2), sampled every dt = 50 ms. The "planner"
answers state k after a known latency (4..12 ms, 70 ms for every 25th state), and reports
its own command latency (0.5..1.1 ms, its percentiles over the run so far); the plant
applies the last command that arrived before it steps (the held command). Every message's
log time is known, so the tests can compute every expected number independently.

Two writers, neither ours: ``rosbags.rosbag2.Writer`` (storage mcap, topics with a leading
slash, rosbags' own CDR serializer) and ``mcap_ros2.writer.Writer`` (topics without the
slash, small zstd chunks, a planner-parameters metadata record).
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from i2c_ros import tasks

T0_NS = 1_700_000_000_000_000_000
DT_NS = 50_000_000
STATE_DELAY_NS = 1_000_000
A_GRAV = 3.0 * 9.80665 / 2.0
TYPES = {
    'state': 'sensor_msgs/msg/JointState',
    'command': 'sensor_msgs/msg/JointState',
    'command_covariance': 'std_msgs/msg/Float64MultiArray',
    'plan': 'trajectory_msgs/msg/JointTrajectory',
    'diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}
PARAMETERS = {'task': 'pendulum', 'horizon': '100', 'mode': 'expert',
              'iterations_per_replan': '3', 'alpha0': '0.01'}


def controller(x: np.ndarray) -> float:
    """Energy pumping far from upright, PD near it; saturated at +-2."""
    th = (x[0] + np.pi) % (2 * np.pi) - np.pi
    if abs(th) < 0.6:
        u = -(30.0 * th + 8.0 * x[1]) / 3.0
    else:
        energy = 0.5 * x[1] ** 2 + A_GRAV * np.cos(x[0])
        u = 1.5 * (A_GRAV - energy) * (np.sign(x[1]) if x[1] != 0 else 1.0)
    return float(np.clip(u, -2.0, 2.0))


def stamp(ns: int) -> dict:
    return {'sec': ns // 1_000_000_000, 'nanosec': ns % 1_000_000_000}


@dataclass
class Run:
    """The arrays of a synthetic run and its messages in log-time order."""

    n: int
    xs: np.ndarray
    us: np.ndarray
    applied: np.ndarray
    latency_ms: np.ndarray
    planner_ms: np.ndarray
    solve_ms: np.ndarray
    gate: np.ndarray
    alpha: np.ndarray
    stamps: np.ndarray
    events: list = field(default_factory=list)

    def topic_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for _, topic, _ in self.events:
            counts[topic] = counts.get(topic, 0) + 1
        return counts


def make_run(n: int = 160, plan_every: int = 4, seed: int = 0, horizon: int = 100) -> Run:
    """Simulate the closed loop and build every message (payloads as plain dicts)."""
    task = tasks.make('pendulum')
    rng = np.random.default_rng(seed)
    x = np.array([np.pi - 0.05, 0.0])
    xs, us, applied, lat, logs = [], [], [], [], []
    events: list = []
    solve = 3.0 + ((np.arange(n) * 13) % 17) * 0.5
    gate = (np.arange(n) % 4) != 0
    alpha = 0.01 * (1.0 + np.arange(n) / 50.0)
    planner_ms = 0.5 + (np.arange(n) % 7) * 0.1
    stamps = T0_NS + np.arange(n, dtype=np.int64) * DT_NS
    for k in range(n):
        st = int(stamps[k])
        xs.append(x.copy())
        u = controller(x)
        us.append(u)
        latency_ns = 70_000_000 if k % 25 == 12 else (4 + (k * 7) % 9) * 1_000_000
        lat.append(latency_ns / 1e6)
        cmd_log = st + latency_ns
        logs.append(cmd_log)
        s_log = st + STATE_DELAY_NS
        events.append((s_log, 'state', {
            'header': {'stamp': stamp(st), 'frame_id': ''}, 'name': ['pendulum'],
            'position': [float(x[0])], 'velocity': [float(x[1])], 'effort': []}))
        events.append((cmd_log, 'command', {
            'header': {'stamp': stamp(st), 'frame_id': ''}, 'name': ['pendulum'],
            'position': [], 'velocity': [], 'effort': [u]}))
        var = 0.01 * (1 + k % 5)
        events.append((cmd_log + 100_000, 'command_covariance', {
            'layout': {'dim': [{'label': 'rows', 'size': 1, 'stride': 1},
                               {'label': 'cols', 'size': 1, 'stride': 1}], 'data_offset': 0},
            'data': [var]}))
        values = {'solve_ms': repr(float(solve[k])), 'iterations': str(2 + k % 3),
                  'alpha': repr(float(alpha[k])), 'expected_cost': repr(1000.0 / (1 + k)),
                  'gate_inside': 'true' if gate[k] else 'false', 'replans': str(k + 1),
                  'overruns': str(k // 50), 'rejected_states': '0',
                  'state_age_ms': repr(latency_ns / 1e6), 'task': 'pendulum',
                  'command_latency_ms_p50': repr(float(np.percentile(planner_ms[:k + 1], 50))),
                  'command_latency_ms_p99': repr(float(np.percentile(planner_ms[:k + 1], 99))),
                  'command_latency_ms_max': repr(float(planner_ms[:k + 1].max()))}
        events.append((cmd_log + 200_000, 'diagnostics', {
            'header': {'stamp': stamp(cmd_log), 'frame_id': ''},
            'status': [{'level': 0, 'name': 'i2c_planner', 'message': 'ok',
                        'hardware_id': 'i2c',
                        'values': [{'key': a, 'value': b} for a, b in values.items()]}]}))
        if k % 20 == 0:
            events.append((s_log + 500_000, 'diagnostics', {
                'header': {'stamp': stamp(s_log), 'frame_id': ''},
                'status': [{'level': 0, 'name': 'simulator', 'message': 'running',
                            'hardware_id': 'sim',
                            'values': [{'key': 'steps', 'value': str(k)}]}]}))
        if k % plan_every == 0:
            px, points = x.copy(), []
            for t in range(horizon + 1):
                pu = controller(px) if t < horizon else None
                points.append({
                    'positions': [float(px[0])], 'velocities': [float(px[1])],
                    'accelerations': [], 'effort': [pu] if pu is not None else [],
                    'time_from_start': stamp(t * DT_NS)})
                if pu is not None:
                    px = task.dynamics(px[None], np.array([[pu]]))[0]
            events.append((cmd_log + 300_000, 'plan', {
                'header': {'stamp': stamp(st), 'frame_id': ''}, 'joint_names': ['pendulum'],
                'points': points}))
        # the plant steps just before it publishes state k+1: last command logged by then
        next_log = st + DT_NS + STATE_DELAY_NS
        arrived = [(logs[j], us[j]) for j in range(max(0, k - 3), k + 1) if logs[j] < next_log]
        held = max(arrived)[1] if arrived else 0.0
        applied.append(held)
        x = task.dynamics(x[None], np.array([[held]]))[0]
        x = x + rng.normal(0.0, 1e-3, size=2)
    events.sort(key=lambda e: e[0])
    return Run(n=n, xs=np.array(xs), us=np.array(us), applied=np.array(applied),
               latency_ms=np.array(lat), planner_ms=planner_ms, solve_ms=solve, gate=gate,
               alpha=alpha, stamps=stamps, events=events)


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _build(ts, msgtype: str, value: dict):
    """A rosbags message object of ``msgtype`` from a nested dict."""
    cls = ts.types[msgtype]
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name == '__msgtype__' or f.type.startswith('ClassVar'):
            continue
        v = value[f.name]
        kind = f.type
        nested = re.fullmatch(r'(\w+)__msg__(\w+)', kind)
        listed = re.fullmatch(r'list\[(\w+)__msg__(\w+)\]', kind)
        if nested:
            v = _build(ts, f'{nested[1]}/msg/{nested[2]}', v)
        elif listed:
            v = [_build(ts, f'{listed[1]}/msg/{listed[2]}', item) for item in v]
        elif kind.startswith('np.ndarray'):
            v = np.asarray(v, dtype=np.float64)
        kwargs[f.name] = v
    return cls(**kwargs)


def write_rosbags(run: Run, path: Path, slash: bool = True) -> Path:
    """Write ``run`` with rosbags' rosbag2 writer (storage mcap); returns the bag directory."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = _typestore()
    prefix = '/' if slash else ''
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {topic: writer.add_connection(prefix + topic, msgtype, typestore=ts)
                 for topic, msgtype in TYPES.items()}
        for log, topic, payload in run.events:
            msg = _build(ts, TYPES[topic], payload)
            writer.write(conns[topic], log, ts.serialize_cdr(msg, TYPES[topic]))
    return path


def write_mcap(run: Run, path: Path, chunk_size: int = 4096, slash: bool = False,
               parameters: dict | None = None, simulator: dict | None = None) -> Path:
    """Write ``run`` with the mcap + mcap_ros2 writer; returns the file."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer

    ts = _typestore()
    prefix = '/' if slash else ''
    with path.open('wb') as f:
        writer = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        schemas = {}
        for msgtype in sorted(set(TYPES.values())):
            text, _ = ts.generate_msgdef(msgtype, ros_version=2)
            schemas[msgtype] = writer.register_msgdef(msgtype, text)
        writer.add_metadata('i2c_ros.planner_parameters',
                            dict(PARAMETERS if parameters is None else parameters))
        if simulator is not None:
            writer.add_metadata('i2c_ros.simulator_parameters', dict(simulator))
        for log, topic, payload in run.events:
            writer.write_message(prefix + topic, schemas[TYPES[topic]], payload,
                                 log_time=log, publish_time=log)
        writer.finish()
    return path
