"""simulator_node as a process over real DDS: rate, held commands, timeout, bad commands,
recording, and the bag after SIGINT, SIGTERM and SIGKILL."""
from __future__ import annotations

import json
import math
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from i2c_ros import tasks
from i2c_ros.ros.conversions import (
    command_to_msg,
    covariance_to_msg,
    diagnostics_to_msg,
    plan_to_msg,
)
from i2c_ros.ros.qos import COMMAND_QOS, DIAGNOSTICS_QOS, PLAN_QOS, STATE_QOS

pytestmark = pytest.mark.ros

PENDULUM = tasks.pendulum()
CARTPOLE = tasks.cartpole()
G, DAMPING = 9.80665, 0.01


class Peer:
    """The test's side: publishers on every topic the simulator reads, a state listener."""

    def __init__(self, ros) -> None:
        node = ros.node
        self.ros = ros
        self.states: list[tuple[float, JointState]] = []
        self.status: dict[str, str] = {}
        node.create_subscription(JointState, 'state',
                                 lambda m: self.states.append((time.monotonic(), m)), STATE_QOS)
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, DIAGNOSTICS_QOS)
        self.command = node.create_publisher(JointState, 'command', COMMAND_QOS)
        self.covariance = node.create_publisher(Float64MultiArray, 'command_covariance',
                                                COMMAND_QOS)
        self.plan = node.create_publisher(JointTrajectory, 'plan', PLAN_QOS)
        self.diagnostics = node.create_publisher(DiagnosticArray, '/diagnostics',
                                                 DIAGNOSTICS_QOS)
        self.sent = {'/command': 0, '/command_covariance': 0, '/plan': 0, '/diagnostics': 0}

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == 'simulator':
                self.status = {kv.key: kv.value for kv in status.values}

    def wait_ready(self, proc, processes) -> None:
        """Wait for the first state and for the simulator to subscribe to every topic."""
        pubs = (self.command, self.covariance, self.plan, self.diagnostics)

        def ready() -> bool:
            return bool(self.states) and all(p.get_subscription_count() >= 1 for p in pubs)

        if not self.ros.spin_until(lambda: ready() or proc.poll() is not None, 30.0) or \
                proc.poll() is not None:
            pytest.fail('simulator did not come up:\n' + processes.log(proc)[-3000:])

    def send_command(self, task, effort, names=None) -> None:
        msg = command_to_msg(task, np.asarray(effort, dtype=float), time.time_ns())
        if names is not None:
            msg.name = names
        self.command.publish(msg)
        self.sent['/command'] += 1

    def send_raw_command(self, data: bytes) -> None:
        self.command.publish(data)
        self.sent['/command'] += 1

    def send_extras(self, task, i: int) -> None:
        """One covariance, and every other call a plan and a diagnostics array."""
        self.covariance.publish(covariance_to_msg(np.eye(task.nu) * (1.0 + i)))
        self.sent['/command_covariance'] += 1
        if i % 2 == 0:
            states = np.tile(task.x0, (4, 1))
            self.plan.publish(plan_to_msg(task, states, np.zeros((3, task.nu)), time.time_ns()))
            self.diagnostics.publish(diagnostics_to_msg('planner', 'test', 'OK', 'fine',
                                                        {'i': i}, time.time_ns()))
            self.sent['/plan'] += 1
            self.sent['/diagnostics'] += 1

    def wait_status(self, key: str, value: str, timeout: float = 5.0) -> None:
        if not self.ros.spin_until(lambda: self.status.get(key) == value, timeout):
            pytest.fail(f'simulator status {key}={self.status.get(key)!r}, expected {value!r}')


def _read_bag(path: Path):
    """Messages by topic as (log_time, publish_time, sequence, decoded), metadata, summary.

    ``decoded`` is ``None`` for bytes that do not decode (a garbage command).
    """
    by_topic: dict[str, list] = {}
    decoders = {}
    with open(path, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema.id not in decoders:
                decoders[schema.id] = DecoderFactory().decoder_for(channel.message_encoding,
                                                                   schema)
            try:
                decoded = decoders[schema.id](message.data)
            except Exception:  # noqa: BLE001 - recorded as received, decodable or not
                decoded = None
            by_topic.setdefault(channel.topic, []).append(
                (message.log_time, message.publish_time, message.sequence, decoded))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return by_topic, metadata, summary


def _summary(metadata) -> dict:
    return {k: json.loads(v) for k, v in metadata['i2c_ros.simulator_summary'].items()}


def _inferred_inputs(states: list) -> np.ndarray:
    """The input of every step, solved from consecutive recorded pendulum states.

    Inverts the semi-implicit Euler step of method section 7 for ``u``.
    """
    th = np.array([m.position[0] for *_, m in states])
    thd = np.array([m.velocity[0] for *_, m in states])
    dt = PENDULUM.dt
    free = -(3.0 * G / 2.0) * np.sin(th[:-1] + np.pi) - DAMPING * thd[:-1]
    return ((thd[1:] - thd[:-1]) / dt - free) / 3.0


def test_pendulum_holds_times_out_saturates_and_rejects(ros, processes, tmp_path: Path) -> None:
    bag = tmp_path / 'pendulum.mcap'
    # Commands come in bursts (a bad one right after a good one): a reliable, deeper
    # command queue than the default's best effort, keep last 1, so that the counts below
    # are exact (the override applies to that subscription).
    proc = processes.simulator('task:=pendulum', 'process_noise:=1.0e-10', 'seed:=3',
                               'command_timeout:=0.5', 'diagnostics_period:=0.2',
                               f'bag_path:={bag}',
                               'qos_overrides./command.subscription.reliability:=reliable',
                               'qos_overrides./command.subscription.depth:=10')
    peer = Peer(ros)
    peer.wait_ready(proc, processes)

    # Rate: the stamps of 1.5 s of states are dt apart on average.
    first = len(peer.states)
    ros.spin_for(1.5)
    window = [m for _, m in peer.states[first:]]
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in window]
    assert len(window) >= 0.7 * 1.5 / PENDULUM.dt
    assert np.mean(np.diff(stamps)) == pytest.approx(PENDULUM.dt, rel=0.25)

    # A held command (renewed every 0.2 s for 1 s) with bad ones in between.
    bad = [lambda: peer.send_command(PENDULUM, [math.nan]),
           lambda: peer.send_command(PENDULUM, [1.0, 2.0]),
           lambda: peer.send_command(PENDULUM, [1.0], names=['elbow']),
           lambda: peer.send_raw_command(b'\x00\x01\x00\x00\xff\xff\xff\x7f')]
    for i in range(6):
        peer.send_command(PENDULUM, [1.0])
        peer.send_extras(PENDULUM, i)
        if i < len(bad) - 1:
            bad[i]()
        ros.spin_for(0.2)
    last_good = time.monotonic() - 0.2
    ros.spin_until(lambda: time.monotonic() > last_good + 0.3, 1.0)
    bad[-1]()  # a bad command does not renew the timeout
    ros.spin_until(lambda: time.monotonic() > last_good + 1.2, 2.0)
    peer.send_command(PENDULUM, [10.0])  # saturated to u_max = 2
    ros.spin_for(1.0)

    peer.wait_status('rejected_commands', '4')
    assert peer.status['accepted_commands'] == '7'
    assert peer.status['saturated_commands'] == '1'
    assert peer.status['command_timeouts'] == '2'
    assert proc.poll() is None, 'simulator died'
    seen = len(peer.states)
    ros.spin_for(0.3)
    assert len(peer.states) > seen, 'simulator stopped publishing'

    assert processes.stop(proc, signal.SIGINT) == 0
    log = processes.log(proc)
    assert 'rejected command' in log and 'Traceback' not in log

    by_topic, metadata, summary = _read_bag(bag)
    counters = _summary(metadata)
    states = by_topic['/state']
    assert [s[2] for s in states] == list(range(1, len(states) + 1))
    assert len(states) == counters['state_published'] <= counters['steps']
    assert summary.statistics.channel_message_counts
    assert len(by_topic['/command']) == peer.sent['/command'] == 11
    assert len(by_topic['/command_covariance']) == peer.sent['/command_covariance']
    assert peer.sent['/plan'] >= 2 and counters['received'] == {'/plan': peer.sent['/plan'],
                                                                '/policy': 0}
    assert len(by_topic['/plan']) == math.ceil(peer.sent['/plan'] / 10)  # one in 10, the first
    sim_diags = [d for d in by_topic['/diagnostics'] if d[3].status[0].name == 'simulator']
    assert len(sim_diags) == counters['diagnostics_published']
    assert len(by_topic['/diagnostics']) - len(sim_diags) == peer.sent['/diagnostics']
    assert (counters['rejected_commands'], counters['accepted_commands']) == (4, 7)
    for log_time, publish_time, _, msg in states:  # publish_time is the header stamp
        assert publish_time == msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
        assert 0 <= log_time - publish_time < 10 ** 6

    # The inputs applied, solved from the recorded states: 0, then 1 while commanded,
    # 0 after the timeout, 2 (saturated), 0 again; nothing else.
    u = _inferred_inputs(states)
    levels = np.array([0.0, 1.0, 2.0])
    nearest = np.abs(u[:, None] - levels[None, :]).argmin(axis=1)
    assert np.max(np.abs(u - levels[nearest])) < 1e-3
    runs = [int(nearest[0])] + [int(b) for a, b in zip(nearest, nearest[1:]) if a != b]
    assert runs == [0, 1, 0, 2, 0]

    # Timing: u = 1 from the step after the first command; zero 0.5 s after the last one.
    commands = [c for c in by_topic['/command'] if c[3] is not None
                and list(c[3].effort) == [1.0] and list(c[3].name) == ['pendulum']]
    assert len(commands) == 6
    one = np.flatnonzero(nearest == 1)
    first_one_time, after_one_time = states[one[0] + 1][0], states[one[-1] + 2][0]
    delay = (first_one_time - commands[0][0]) * 1e-9
    assert 0 < delay <= PENDULUM.dt + 0.3
    gap = (after_one_time - commands[-1][0]) * 1e-9
    assert 0.5 <= gap <= 0.5 + PENDULUM.dt + 0.3

    params = {k: json.loads(v) for k, v in metadata['i2c_ros.simulator_parameters'].items()}
    assert params['task'] == 'pendulum' and params['process_noise'] == 1e-10
    assert params['initial_state'] == pytest.approx([math.pi, 0.0])
    assert params['command_timeout'] == 0.5 and params['bag_path'] == str(bag)


def test_cartpole_bag_after_sigterm(ros, processes, tmp_path: Path) -> None:
    bag = tmp_path / 'cartpole.mcap'
    proc = processes.simulator('task:=cartpole', 'diagnostics_period:=0.2', f'bag_path:={bag}')
    peer = Peer(ros)
    peer.wait_ready(proc, processes)
    for i in range(60):
        peer.send_command(CARTPOLE, [0.05 * (i % 7) - 0.15])
        if i % 3 == 0:
            peer.send_extras(CARTPOLE, i // 3)
        ros.spin_for(0.02)
    peer.wait_status('accepted_commands', '60')
    assert peer.status['task'] == 'cartpole'
    assert float(peer.status['step_rate']) > 0.6 / CARTPOLE.dt

    # Runtime parameters: command_timeout may change; task is read-only; ranges hold.
    client = AsyncParameterClient(ros.node, 'simulator_node')
    assert client.wait_for_services(timeout_sec=10.0)
    future = client.set_parameters([Parameter('command_timeout', value=2.0),
                                    Parameter('task', value='pendulum'),
                                    Parameter('process_noise', value=-1.0)])
    assert ros.spin_until(future.done, 10.0)
    assert [r.successful for r in future.result().results] == [True, False, False]
    assert processes.stop(proc, signal.SIGTERM) == 0

    by_topic, metadata, summary = _read_bag(bag)
    counters = _summary(metadata)
    sent = {t: n for t, n in peer.sent.items() if t != '/diagnostics'}
    sent['/plan'] = math.ceil(sent['/plan'] / 10)  # record_plans_every: one in 10, the first
    assert {t: len(v) for t, v in by_topic.items() if t not in ('/diagnostics', '/state')} \
        == sent
    assert len(by_topic['/state']) == counters['state_published'] > 0
    assert len(peer.states) <= counters['state_published']
    assert len(by_topic['/diagnostics']) == counters['diagnostics_published'] + \
        peer.sent['/diagnostics']
    assert counters['recorded'] == {t: len(v) for t, v in by_topic.items()}
    stats = summary.statistics.channel_message_counts
    assert sum(stats.values()) == sum(len(v) for v in by_topic.values())
    log_times = [s[0] for s in by_topic['/state']]
    period = (log_times[-1] - log_times[0]) * 1e-9 / (len(log_times) - 1)
    assert period == pytest.approx(CARTPOLE.dt, rel=0.35)
    assert (log_times[1] - log_times[0]) * 1e-9 > 0.5 * CARTPOLE.dt  # no late first step
    params = {k: json.loads(v) for k, v in metadata['i2c_ros.simulator_parameters'].items()}
    assert (params['task'], params['command_timeout']) == ('cartpole', 2.0)
    assert counters['process_noise'] == 1e-6
    state = by_topic['/state'][-1][3]
    assert list(state.name) == ['cart', 'pole'] and len(state.velocity) == 2

    with AnyReader([bag]) as reader:  # a finalised file, as rosbags reads it
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {t: len(v) for t, v in by_topic.items()}
        conn = next(c for c in reader.connections if c.topic == '/command')
        efforts = [reader.deserialize(raw, conn.msgtype).effort[0]
                   for _, _, raw in reader.messages([conn])]
        assert efforts == pytest.approx([0.05 * (i % 7) - 0.15 for i in range(60)])


def test_sigkill_keeps_completed_chunks(ros, processes, tmp_path: Path, mcap_prefix) -> None:
    bag = tmp_path / 'killed.mcap'
    proc = processes.simulator('task:=pendulum', 'diagnostics_period:=0.25',
                               f'bag_path:={bag}')
    peer = Peer(ros)
    peer.wait_ready(proc, processes)
    sent_at = []
    for i in range(30):
        peer.send_command(PENDULUM, [0.01 * i])
        sent_at.append(time.time_ns())
        ros.spin_for(0.1)
    kill_ns = time.time_ns()
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)

    messages, metadata, complete = mcap_prefix(bag)
    assert not complete
    assert 'i2c_ros.simulator_parameters' in metadata
    assert 'rosbag2' not in metadata and 'i2c_ros.simulator_summary' not in metadata
    states = [m for t, m, _ in messages if t == '/state']
    assert [m.sequence for m in states] == list(range(1, len(states) + 1))
    assert states[-1].log_time >= kill_ns - 1.5e9  # at most ~1 s lost
    commands = [d.effort[0] for t, _, d in messages if t == '/command']
    older = [0.01 * i for i, t in enumerate(sent_at) if t < kill_ns - 1.5e9]
    assert len(older) >= 10
    assert commands[:len(older)] == pytest.approx(older)


@pytest.mark.startup
def test_invalid_parameters_fail_cleanly(processes, tmp_path: Path) -> None:
    bad_task = processes.simulator('task:=acrobot', "bag_path:=''", name='bad_task')
    bad_state = processes.simulator('initial_state:=[1.0, 2.0, 3.0]', "bag_path:=''",
                                    name='bad_state')
    assert bad_task.wait(timeout=30) == 1
    assert bad_state.wait(timeout=30) == 1
    assert "unknown task 'acrobot'; choose one of pendulum, cartpole" in processes.log(bad_task)
    assert 'initial_state must hold 2 finite values' in processes.log(bad_state)
    assert not (tmp_path / 'bags').exists()


ARM_REACH = 'task:=i2c_ros.tasks.robots.arms:arm_reach'
PANDA_ARM = [f'panda_joint{i}' for i in range(1, 8)]
PANDA_FINGERS = ['panda_finger_joint1', 'panda_finger_joint2']


def test_the_panda_with_locked_fingers_reports_them_held_and_refuses_efforts_for_them(
        ros, processes, tmp_path: Path) -> None:
    """The fingers are held as a position controller holds them: in every state (and the
    bag) after the arm's joints, at their locked 0.02 m with zero velocity."""
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    bag = tmp_path / 'panda.mcap'
    proc = processes.simulator(ARM_REACH, 'task_args:="{name: panda}"', 'process_noise:=0.0',
                               'diagnostics_period:=0.2', f'bag_path:={bag}')
    peer = Peer(ros)
    peer.wait_ready(proc, processes)
    state = peer.states[-1][1]
    assert list(state.name) == PANDA_ARM + PANDA_FINGERS
    assert list(state.position[7:]) == [0.02, 0.02] and list(state.velocity[7:]) == [0.0, 0.0]
    assert np.all(np.isfinite(state.position)) and not list(state.effort)
    assert '; locked panda_finger_joint1 at 0.02, panda_finger_joint2 at 0.02)' \
        in processes.log(proc)

    peer.send_command(PENDULUM, np.zeros(9), names=PANDA_ARM + PANDA_FINGERS)
    ros.spin_for(0.2)  # taken before the next one (keep last 1: it would replace it)
    peer.send_command(PENDULUM, np.zeros(7), names=PANDA_ARM[::-1])
    peer.wait_status('accepted_commands', '1')
    assert peer.status['rejected_commands'] == '1'
    assert processes.stop(proc, signal.SIGINT) == 0
    log = processes.log(proc)
    assert ("command names locked joints ['panda_finger_joint1', 'panda_finger_joint2'], "
            'which are held at their positions') in log and 'Traceback' not in log
    states = [m for *_, m in _read_bag(bag)[0]['/state']]
    assert states and all(list(m.name) == PANDA_ARM + PANDA_FINGERS for m in states)
    assert all(list(m.position[7:]) == [0.02, 0.02] for m in states)


UR5_JOINTS = ['shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
              'wrist_2_joint', 'wrist_3_joint']


def test_the_ur5_is_drawn_only_while_watched_and_the_goals_sent_to_the_planner_are_recorded(
        ros, processes, tmp_path: Path) -> None:
    """robot_markers: in the URDF's root frame, a link per joint and the tool's, recorded
    from the start but sent only once someone subscribes; goal_pose and goal_joints (no
    planner here) recorded as received, and analysed per goal."""
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    from geometry_msgs.msg import PoseStamped
    from visualization_msgs.msg import MarkerArray

    from i2c_ros.analysis.analyze import analyze_bag
    from i2c_ros.ros.qos import MARKERS_QOS

    bag = tmp_path / 'ur5.mcap'
    proc = processes.simulator('task:=ur5_reach', 'process_noise:=0.0', 'robot_markers_rate:=50.0',
                               'diagnostics_period:=0.2', f'bag_path:={bag}')
    peer = Peer(ros)
    pose = ros.node.create_publisher(PoseStamped, 'goal_pose', COMMAND_QOS)
    joints = ros.node.create_publisher(JointState, 'goal_joints', COMMAND_QOS)
    peer.wait_ready(proc, processes)
    assert ros.spin_until(lambda: pose.get_subscription_count() >= 1
                          and joints.get_subscription_count() >= 1, 10.0)
    ros.spin_for(0.5)
    peer.wait_status('robot_markers_sent', '0')  # nobody watches: none sent
    assert ros.node.count_publishers('/robot_markers') == 1

    goal = PoseStamped()
    goal.header.frame_id = 'world'
    goal.pose.position.x, goal.pose.position.y, goal.pose.position.z = 0.45, 0.2, 0.35
    goal.pose.orientation.w = 0.0  # all zero: no orientation (a Quaternion's default is w 1)
    pose.publish(goal)
    arrays: list = []
    ros.node.create_subscription(MarkerArray, 'robot_markers', arrays.append, MARKERS_QOS)
    assert ros.spin_until(lambda: len(arrays) >= 5, 10.0), processes.log(proc)[-2000:]
    joints.publish(JointState(name=UR5_JOINTS, position=[0.5, -1.3, 1.5, -1.8, -1.57, 0.0]))
    ros.spin_for(0.3)
    links, spheres = arrays[-1].markers
    assert {links.header.frame_id, spheres.header.frame_id} == {'world'}
    assert (links.ns, links.type, spheres.ns, spheres.type) == (
        'links', links.LINE_LIST, 'joints', spheres.SPHERE_LIST)
    assert len(links.points) == 2 * (6 + 1) and len(spheres.points) == 6
    assert int(peer.status['robot_markers_sent']) > 0
    assert processes.stop(proc, signal.SIGINT) == 0

    by_topic, _, _ = _read_bag(bag)
    (recorded_pose,) = [m for *_, m in by_topic['/goal_pose']]
    assert recorded_pose.header.frame_id == 'world'
    assert recorded_pose.pose.position.x == 0.45 and recorded_pose.pose.orientation.w == 0.0
    (recorded_joints,) = [m for *_, m in by_topic['/goal_joints']]
    assert list(recorded_joints.name) == UR5_JOINTS
    markers = by_topic['/robot_markers']  # recorded before anyone watched, too
    assert len(markers) > len(arrays) and markers[0][0] < by_topic['/goal_pose'][0][0]
    assert all(m.markers[0].header.frame_id == 'world' for *_, m in markers)
    summary = analyze_bag(bag).summary
    assert [g['kind'] for g in summary['goals']] == ['pose', 'joints']
    assert summary['goals'][0]['position'] == [0.45, 0.2, 0.35]
    assert summary['goals'][0]['states'] > 0 and summary['goals_refused'] == 0
    assert summary['topics']['/robot_markers']['count'] == len(markers)
