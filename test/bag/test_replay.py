"""``i2c-ros replay``: republishing over DDS on a private domain, and the planner replay."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bagdata import PARAMETERS, Run, make_run, write_mcap

ROOT = Path(__file__).resolve().parents[2]
FAKE_PLANNER = Path(__file__).resolve().parent / 'fake_planner.py'


def cli_popen(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, '-m', 'i2c_ros.cli', *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen[str], timeout: float) -> tuple[str, str]:
    try:
        return proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


class Listener:
    """An rclpy subscriber in the test process, on the test's private domain."""

    def __init__(self, domain: int, topics: list[str]) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import JointState

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('bag_replay_listener', context=self.context)
        self.arrivals: dict[str, list[float]] = {t: [] for t in topics}
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        for topic in topics:
            self.node.create_subscription(
                JointState, topic, lambda _m, t=topic: self.arrivals[t].append(time.monotonic()),
                qos)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_while(self, proc: subprocess.Popen[str], timeout: float,
                   until: int | None = None) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end and proc.poll() is None:
            self.executor.spin_once(timeout_sec=0.02)
            if until is not None and sum(len(v) for v in self.arrivals.values()) >= until:
                return
        grace = time.monotonic() + 0.5
        while time.monotonic() < grace:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.mark.ros
def test_replay_count_and_timing(run: Run, mcap_bag: Path, ros_domain_ids: list[int]) -> None:
    listener = Listener(ros_domain_ids[0], ['/state', '/command'])
    try:
        proc = cli_popen('replay', str(mcap_bag), '--topics', '/state', 'command',
                         '--rate', '4', '--wait', '10', '--json')
        try:
            listener.spin_while(proc, timeout=40)
        finally:
            out, err = finish(proc, timeout=20)
    finally:
        listener.close()
    assert proc.returncode == 0, err
    result = json.loads(out)
    assert result['published'] == {'state': run.n, 'command': run.n}
    states = listener.arrivals['/state']
    assert len(states) == run.n and len(listener.arrivals['/command']) == run.n
    recorded = [e[0] for e in run.events if e[1] == 'state']
    expected = (recorded[-1] - recorded[0]) / 1e9 / 4
    assert states[-1] - states[0] == pytest.approx(expected, rel=0.25, abs=0.2)
    middle = states[run.n // 2] - states[0]
    assert middle == pytest.approx(expected / 2, rel=0.3, abs=0.2)


@pytest.mark.ros
def test_replay_loop_until_interrupted(run: Run, mcap_bag: Path,
                                       ros_domain_ids: list[int]) -> None:
    listener = Listener(ros_domain_ids[0], ['/state'])
    try:
        proc = cli_popen('replay', str(mcap_bag), '--topics', 'state', '--rate', '16',
                         '--loop', '--wait', '10')
        try:
            listener.spin_while(proc, timeout=40, until=run.n + 20)
            assert proc.poll() is None, 'a looping replay must keep going'
            proc.send_signal(signal.SIGINT)
        finally:
            out, err = finish(proc, timeout=20)
    finally:
        listener.close()
    assert proc.returncode == 0 and 'Traceback' not in err, err
    assert len(listener.arrivals['/state']) >= run.n + 20
    assert 'interrupted' in out


@pytest.mark.ros
def test_planner_replay_with_a_stand_in_planner(tmp_path: Path,
                                                ros_domain_ids: list[int]) -> None:
    run = make_run(n=40, plan_every=10)
    bag = write_mcap(run, tmp_path / 'short.mcap')
    seen = tmp_path / 'params.json'
    proc = cli_popen('replay', str(bag), '--planner', '--rate', '2', '--json',
                     '--domain-id', str(ros_domain_ids[1]),
                     '--planner-command', f'{sys.executable} {FAKE_PLANNER} {seen}')
    out, err = finish(proc, timeout=60)
    assert proc.returncode == 0, err
    result = json.loads(out)
    assert result['domain_id'] == ros_domain_ids[1]
    assert result['states_sent'] == run.n and result['recorded_commands'] == run.n
    assert result['matched'] == run.n and result['unanswered_states'] == 0
    assert result['rms'] == [0.0] and result['max_abs'] == 0.0
    assert result['planner_exit_code'] == 0
    assert json.loads(seen.read_text()) == PARAMETERS


@pytest.mark.ros
def test_planner_replay_with_the_planner_node(tmp_path: Path,
                                              ros_domain_ids: list[int]) -> None:
    """The real planner, fed the recorded states, answers like the recording's controller.

    The recorded commands are a saturated swing-up (+2 while the pendulum swings one way,
    -2 after the turn); the planner's answers to the same states agree on all but about
    one. A planner that answered zero would differ by the RMS of the recorded commands
    (2.0), one that pushed the other way by about 4, one stuck at either limit by more than
    2.6, one that read the state in the wrong order or sign by as much.
    """
    run = make_run(n=40, plan_every=10)
    params = {'task': '"pendulum"', 'warmup_iterations': '30', 'iterations_per_replan': '3'}
    bag = write_mcap(run, tmp_path / 'short.mcap', parameters=params)
    proc = cli_popen('replay', str(bag), '--planner', '--json', '--startup-timeout', '120',
                     '--domain-id', str(ros_domain_ids[1]))
    out, err = finish(proc, timeout=240)
    assert proc.returncode == 0, err
    result = json.loads(out)
    assert result['task'] == 'pendulum' and result['states_sent'] == run.n
    assert result['parameters']['warmup_iterations'] == 30
    assert result['recorded_commands'] == run.n
    assert run.n >= result['matched'] >= 0.8 * run.n
    zero_planner_rms = float(np.sqrt(np.mean(run.us ** 2)))
    assert zero_planner_rms == pytest.approx(2.0)
    assert len(result['rms']) == 1 and result['rms'][0] == pytest.approx(result['rms_all'])
    assert result['rms_all'] < 0.6 * zero_planner_rms, result
    assert result['fresh_solve_ms_p50'] is not None and result['fresh_solve_ms_p50'] > 0
    assert result['planner_exit_code'] == 0


def test_replay_errors_are_one_line(mcap_bag: Path, tmp_path: Path) -> None:
    for args in (['replay', str(mcap_bag), '--topics', 'nope'],
                 ['replay', str(tmp_path / 'missing.mcap')],
                 ['replay', str(mcap_bag), '--rate', '0'],
                 ['replay', str(mcap_bag), '--planner', '--loop'],
                 ['replay', str(mcap_bag), '--planner', '--task', 'cartpole']):
        p = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', *args], cwd=ROOT,
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == 2, (args, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1 and 'Traceback' not in p.stderr
        if '--task' in args:
            assert "task 'cartpole' has the joints ['cart', 'pole']" in p.stderr, p.stderr


def test_the_planner_replay_takes_states_that_carry_the_locked_joints() -> None:
    """The simulator records a task's locked joints after its own: the replay's check
    takes them, and refuses states without them."""
    from i2c_ros import tasks
    from i2c_ros.ros.conversions import state_to_msg
    from i2c_ros.ros.replay.planner_replay import check_matches

    cartpole = tasks.cartpole()
    gripped = cartpole.with_options(locked_joints=('finger',), locked_positions=(0.02,))
    check_matches(gripped, state_to_msg(gripped, np.zeros(4), 0))
    check_matches(cartpole, state_to_msg(cartpole, np.zeros(4), 0))
    with pytest.raises(ValueError, match="bag's states have \\['cart', 'pole'\\]"):
        check_matches(gripped, state_to_msg(cartpole, np.zeros(4), 0))
