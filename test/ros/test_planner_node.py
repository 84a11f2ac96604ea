"""planner_node over real DDS: parameters, bad input, timeouts, restarts."""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from sensor_msgs.msg import JointState

from i2c_ros import tasks
from i2c_ros.ros.conversions import ns_to_stamp, state_to_msg

pytestmark = pytest.mark.ros
PENDULUM = tasks.pendulum()


def start_planner(processes, *params: str, name: str = 'planner'):
    # statuses at 20 Hz, as fast as the replans: the checks read the last one after a drive
    args = [sys.executable, '-m', 'i2c_ros.ros.planner_node', '--ros-args',
            '-p', 'warmup_iterations:=40', '-p', 'state_timeout:=0.4',
            '-p', 'diagnostics_period:=0.05']
    for p in params:
        args += ['-p', p]
    return processes.start(args, name)


class Client:
    """Records what the planner publishes and talks to its parameter services."""

    def __init__(self, ros):
        self.ros = ros
        node = ros.node
        self.commands: list[JointState] = []
        self.status: list[DiagnosticStatus] = []
        node.create_subscription(JointState, 'command', self.commands.append, 50)
        node.create_subscription(DiagnosticArray, '/diagnostics', self._diag, 50)
        self.state_pub = node.create_publisher(JointState, 'state', 10)
        self.set_cli = node.create_client(SetParameters, '/planner_node/set_parameters')
        self.get_cli = node.create_client(GetParameters, '/planner_node/get_parameters')

    def _diag(self, msg: DiagnosticArray) -> None:
        self.status += [s for s in msg.status if s.name == 'i2c_planner']

    def last_values(self) -> dict[str, str]:
        return {kv.key: kv.value for kv in self.status[-1].values} if self.status else {}

    def wait_ready(self, proc, processes, timeout: float = 120.0) -> None:
        ok = self.ros.spin_until(lambda: 'ready' in processes.log(proc)
                                 and self.set_cli.service_is_ready()
                                 and self.state_pub.get_subscription_count() > 0, timeout)
        assert ok, processes.log(proc)[-2000:]

    def call(self, client, request, timeout: float = 10.0):
        future = client.call_async(request)
        assert self.ros.spin_until(future.done, timeout), 'service call timed out'
        return future.result()

    def set(self, name: str, value):
        if isinstance(value, bool):
            pv = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
        elif isinstance(value, int):
            pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
        elif isinstance(value, float):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        else:
            pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        req = SetParameters.Request(parameters=[Parameter(name=name, value=pv)])
        return self.call(self.set_cli, req).results[0]

    def get(self, name: str):
        value = self.call(self.get_cli, GetParameters.Request(names=[name])).values[0]
        return {ParameterType.PARAMETER_INTEGER: value.integer_value,
                ParameterType.PARAMETER_DOUBLE: value.double_value,
                ParameterType.PARAMETER_STRING: value.string_value,
                ParameterType.PARAMETER_BOOL: value.bool_value}[value.type]

    def drive(self, seconds: float, x: np.ndarray | None = None) -> np.ndarray:
        """Publish states of a noiseless pendulum under the planner's commands."""
        x = PENDULUM.x0.copy() if x is None else x
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            u = np.array(self.commands[-1].effort) if self.commands else np.zeros(1)
            x = PENDULUM.dynamics(x[None], u[None])[0]
            self.state_pub.publish(state_to_msg(PENDULUM, x, time.time_ns()))
            self.ros.spin_for(PENDULUM.dt)
        return x


def test_parameters_valid_invalid_and_read_only(ros, processes):
    proc = start_planner(processes)
    client = Client(ros)
    client.wait_ready(proc, processes)
    client.drive(1.0)
    assert client.last_values().get('iterations') == '10'

    result = client.set('iterations_per_replan', 3)
    assert result.successful
    client.drive(1.0)
    assert client.last_values()['iterations'] == '3'
    assert client.get('iterations_per_replan') == 3

    refused = client.set('iterations_per_replan', 0)
    assert not refused.successful and refused.reason
    refused = client.set('mode', 'closed_loop')
    assert not refused.successful and 'mode must be one of' in refused.reason
    refused = client.set('alpha_damping', 'high')
    assert not refused.successful
    assert client.get('mode') == 'expert'
    assert client.get('iterations_per_replan') == 3

    assert client.set('replan_trigger', 'timer').successful
    assert client.set('replan_rate', 10.0).successful
    replans = int(client.last_values()['replans'])
    client.drive(1.0)
    assert 5 <= int(client.last_values()['replans']) - replans <= 14
    assert proc.poll() is None

    read_only = client.set('task', 'cartpole')
    assert not read_only.successful and read_only.reason
    assert client.get('task') == 'pendulum'
    assert processes.stop(proc) == 0


def _bad_states(now_ns: int) -> list[JointState]:
    nan = state_to_msg(PENDULUM, np.array([np.nan, 0.0]), now_ns)
    inf = state_to_msg(PENDULUM, np.array([0.0, np.inf]), now_ns + 1)
    short = state_to_msg(PENDULUM, np.array([3.0, 0.0]), now_ns + 2)
    short.velocity = []
    unknown = state_to_msg(PENDULUM, np.array([3.0, 0.0]), now_ns + 3)
    unknown.name = ['elbow']
    past = state_to_msg(PENDULUM, np.array([3.0, 0.0]), now_ns - 10_000_000_000)
    return [nan, inf, short, unknown, past]


def test_bad_states_are_counted_and_never_yield_non_finite_commands(ros, processes):
    proc = start_planner(processes)
    client = Client(ros)
    client.wait_ready(proc, processes)
    x = client.drive(0.5)
    before = len(client.commands)
    for msg in _bad_states(time.time_ns()):
        client.state_pub.publish(msg)
        ros.spin_for(0.05)
    assert len(client.commands) == before
    older = state_to_msg(PENDULUM, x, time.time_ns() - 200_000_000)
    client.drive(0.5, x)
    client.state_pub.publish(older)
    client.drive(0.6, x)
    values = client.last_values()
    assert int(values['rejected_states']) >= 6
    assert int(values['non_finite_commands']) == 0
    efforts = np.array([c.effort[0] for c in client.commands if c.effort])
    assert efforts.size > 10 and np.all(np.isfinite(efforts))
    assert np.all(np.abs(efforts) <= 2.0)
    assert proc.poll() is None
    assert 'refused a state' in processes.log(proc)
    assert processes.stop(proc) == 0


def test_state_timeout_gives_zero_effort_and_a_simulator_restart_recovers(ros, processes,
                                                                           tmp_path):
    planner = start_planner(processes)
    client = Client(ros)
    client.wait_ready(planner, processes)
    sim = processes.simulator('task:=pendulum', f'bag_path:={tmp_path / "a.mcap"}',
                              'wait_for_planner:=true', name='sim1')
    assert ros.spin_until(lambda: len(client.commands) > 20, 60), processes.log(sim)
    assert processes.stop(sim) == 0
    stopped = time.time_ns()

    def late() -> list[JointState]:
        return [c for c in client.commands
                if c.header.stamp.sec * 10**9 + c.header.stamp.nanosec > stopped + 450_000_000]

    assert ros.spin_until(lambda: len(late()) >= 3, 5.0)
    assert all(c.effort[0] == 0.0 for c in late())
    assert any(s.level == DiagnosticStatus.WARN for s in client.status)

    restarted = time.time_ns()
    sim2 = processes.simulator('task:=pendulum', f'bag_path:={tmp_path / "b.mcap"}',
                               'wait_for_planner:=true', name='sim2')

    def answered() -> list[JointState]:
        return [c for c in client.commands
                if c.header.stamp.sec * 10**9 + c.header.stamp.nanosec > restarted
                and c.header.stamp != ns_to_stamp(0)]

    assert ros.spin_until(lambda: len([c for c in answered() if c.effort[0] != 0.0]) > 10,
                          60), processes.log(planner)[-2000:]
    assert planner.poll() is None
    assert processes.stop(sim2) == 0
    assert processes.stop(planner) == 0


EXAMPLES = str(Path(__file__).resolve().parents[2] / 'examples')


def test_planner_runs_a_user_task_from_an_import_path(ros, processes):
    env = {'PYTHONPATH': os.pathsep.join([EXAMPLES, os.environ.get('PYTHONPATH', '')])}
    args = [sys.executable, '-m', 'i2c_ros.ros.planner_node', '--ros-args',
            '-p', 'task:=point_mass:make_task', '-p', "task_args:='{goal: [1.0, 0.5]}'",
            '-p', 'warmup_iterations:=30', '-p', 'state_timeout:=0.4']
    proc = processes.start(args, 'planner', env=env)
    client = Client(ros)
    client.wait_ready(proc, processes)
    assert 'task point_mass' in processes.log(proc)
    msg = JointState()
    msg.name = ['x', 'y']
    msg.position = [0.0, 0.0]
    msg.velocity = [0.0, 0.0]

    def answered() -> bool:  # the state subscription is best effort: a first one may drop
        msg.header.stamp = ns_to_stamp(ros.node.get_clock().now().nanoseconds)
        client.state_pub.publish(msg)
        ros.spin_for(0.1)
        return bool(client.commands)

    assert ros.spin_until(answered, 10.0), processes.log(proc)[-2000:]
    command = client.commands[-1]
    assert list(command.name) == ['x', 'y'] and len(command.effort) == 2
    assert np.all(np.isfinite(command.effort)) and np.all(np.abs(command.effort) <= 1.0)
    assert command.effort[0] > 0.1 and command.effort[1] > 0.05, list(command.effort)


@pytest.mark.startup
@pytest.mark.parametrize(('task', 'reason'), [
    ('point_mass:absent', "'point_mass' has no 'absent'"),
    ('no_such_module:make', "cannot import 'no_such_module'"),
    ('pendulm', "unknown task 'pendulm'"),
])
def test_planner_refuses_a_bad_task_with_one_fatal_line(processes, task, reason):
    env = {'PYTHONPATH': os.pathsep.join([EXAMPLES, os.environ.get('PYTHONPATH', '')])}
    proc = processes.start([sys.executable, '-m', 'i2c_ros.ros.planner_node', '--ros-args',
                            '-p', f'task:={task}'], 'planner', env=env)
    assert proc.wait(timeout=60) != 0
    log = processes.log(proc)
    assert reason in log and 'Traceback' not in log, log
    assert sum('[FATAL]' in line for line in log.splitlines()) == 1, log


ARM_REACH = 'task:=i2c_ros.tasks.robots.arms:arm_reach'
PANDA_ARM = [f'panda_joint{i}' for i in range(1, 8)]
PANDA_FINGERS = ['panda_finger_joint1', 'panda_finger_joint2']
SHUFFLED = [8, 2, 6, 7, 0, 4, 1, 5, 3]
"""An order of the panda's nine joints (arm 0-6, fingers 7-8), as a robot may send them."""


def _panda_state(q: np.ndarray, v: np.ndarray, stamp_ns: int) -> JointState:
    """The whole panda, shuffled: the planned arm joints and the fingers at 0.02 m."""
    names = PANDA_ARM + PANDA_FINGERS
    position, velocity = [*q, 0.02, 0.02], [*v, 0.0, 0.0]
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name = [names[i] for i in SHUFFLED]
    msg.position = [float(position[i]) for i in SHUFFLED]
    msg.velocity = [float(velocity[i]) for i in SHUFFLED]
    return msg


def _log_lines(log: str, text: str) -> list[str]:
    return [line for line in log.splitlines() if text in line]


def test_the_panda_planner_answers_the_whole_robot_and_survives_solver_failures(
        ros, processes):
    """Seven planned joints from task_args' planned_joints; states of all nine, shuffled;
    then states no model survives (velocities of 1e200): throttled ERROR lines, a counter."""
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    from i2c_ros.tasks.robots.arms import ARMS

    planned = '[' + ', '.join(PANDA_ARM) + ']'
    proc = start_planner(processes, ARM_REACH,
                         f'task_args:="{{name: panda, planned_joints: {planned}}}"',
                         'inference:=linearize', 'warmup_iterations:=10',
                         'iterations_per_replan:=2', 'diagnostics_period:=0.2')
    client = Client(ros)
    client.wait_ready(proc, processes)
    assert _log_lines(processes.log(proc), 'planned ' + ', '.join(PANDA_ARM) + '; locked '
                      'panda_finger_joint1 at 0.02, panda_finger_joint2 at 0.02'), \
        processes.log(proc)[-2000:]
    q0 = np.asarray(ARMS['panda'].q0[:7])

    def send(v: float) -> None:
        now = ros.node.get_clock().now().nanoseconds
        client.state_pub.publish(_panda_state(q0, np.full(7, v), now))
        ros.spin_for(0.05)

    assert ros.spin_until(lambda: send(0.0) or len(client.commands) > 5, 20.0), \
        processes.log(proc)[-2000:]
    assert {tuple(c.name) for c in client.commands} == {tuple(PANDA_ARM)}
    assert all(len(c.effort) == 7 and np.all(np.isfinite(c.effort)) for c in client.commands)
    assert ros.spin_until(lambda: send(0.0) or int(client.last_values().get('replans', 0)) > 2,
                          20.0)
    values = client.last_values()
    assert values['planned_joints'] == ','.join(PANDA_ARM)
    assert values['locked_joints'] == ','.join(PANDA_FINGERS)
    assert values['locked_positions'] == '0.02,0.02' and values['rejected_states'] == '0'

    assert ros.spin_until(lambda: send(1e200) or int(
        client.last_values().get('solver_failures', 0)) >= 3, 20.0), processes.log(proc)[-2000:]
    assert client.status[-1].level == DiagnosticStatus.ERROR
    assert 'panda_finger' not in client.status[-1].message  # the locked fingers are not named
    failures = int(client.last_values()['solver_failures'])
    log = processes.log(proc)
    errors = _log_lines(log, '[ERROR]')
    assert errors and len(errors) < failures, log[-3000:]
    assert all('solver failed: E-step failed' in line for line in errors), errors
    assert 'Traceback' not in log and proc.poll() is None
    assert processes.stop(proc) == 0


@pytest.mark.startup
def test_a_failing_warm_up_is_one_fatal_line_naming_the_stiffest_joint(processes):
    """The panda with its fingers planned and an absurd initial-state prior (x0_cov 1e150):
    the E-step fails at its first iteration, and the line names the 15 g fingers."""
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    proc = start_planner(processes, ARM_REACH,
                         'task_args:="{name: panda, planned_joints: null, x0_cov: 1.0e+150}"',
                         'inference:=linearize', 'warmup_iterations:=5')
    assert proc.wait(timeout=120) == 1
    log = processes.log(proc)
    lines = [ln for ln in log.splitlines() if ln.strip() and '[INFO]' not in ln]
    assert len(lines) == 1 and '[FATAL]' in lines[0] and 'Traceback' not in log, log
    assert ('cannot start: the warm-up solve of panda_reach failed: E-step failed at '
            'iteration 1: a covariance lost positive definiteness; joint panda_finger_joint'
            in lines[0]), lines[0]
    assert 'm/s^2 at its effort limit (100 N)' in lines[0] and 'lock it' in lines[0]
