"""Fixtures for tests that run real ROS 2 nodes over DDS.

Every test gets its own ROS domain id (the ``ros_domain_id`` fixture of ``test/conftest.py``:
100-230, held with an exclusive file lock so that concurrent pytest runs never share a
domain) and discovery limited to localhost. Nodes under test run as subprocesses
(:class:`i2c_ros.ros.processes.ChildProcesses`) that are killed at teardown.
"""
from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from i2c_ros.ros.processes import ChildProcesses

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))  # interface_helpers


class RosHarness:
    """An rclpy context, node and executor of the test process on the test's domain."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.context = Context()
        self.context.init(domain_id=domain_id)
        self.node = rclpy.create_node(f'test_harness_{os.getpid()}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        """Process callbacks for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.02, max(end - time.monotonic(), 0.0)))

    def spin_until(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Process callbacks until ``predicate()`` holds or ``timeout`` s pass."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return predicate()

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def ros(ros_domain_id: int) -> Iterator[RosHarness]:
    """A :class:`RosHarness` on the test's domain."""
    harness = RosHarness(ros_domain_id)
    try:
        yield harness
    finally:
        harness.close()


class Processes:
    """Start node subprocesses (output to log files) and kill them all at teardown.

    The children import ``i2c_ros`` from this checkout (first on ``PYTHONPATH``), not from
    wherever the interpreter has it installed.
    """

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        path = os.pathsep.join(p for p in (str(REPO), os.environ.get('PYTHONPATH')) if p)
        self.children = ChildProcesses(log_dir, env={
            **os.environ, 'PYTHONPATH': path, 'PYTHONUNBUFFERED': '1',
            'RCUTILS_COLORIZED_OUTPUT': '0'})

    def start(self, args: list[str], name: str, cwd: Path | None = None,
              env: dict[str, str] | None = None) -> subprocess.Popen[bytes]:
        """Start ``args`` with the test environment, its output in ``<log_dir>/<name>.log``."""
        return self.children.start(args, name, env=env, cwd=cwd or self.log_dir)

    def simulator(self, *params: str, name: str = 'simulator', cwd: Path | None = None,
                  env: dict[str, str] | None = None) -> subprocess.Popen[bytes]:
        """Start ``python -m i2c_ros.ros.simulator_node`` with ``-p`` for each of ``params``."""
        args = [sys.executable, '-m', 'i2c_ros.ros.simulator_node', '--ros-args']
        for p in params:
            args += ['-p', p]
        return self.start(args, name, cwd=cwd, env=env)

    def log(self, proc: subprocess.Popen[bytes]) -> str:
        """Return the output so far of ``proc``."""
        return self.children.log(proc)

    def stop(self, proc: subprocess.Popen[bytes], sig: int = signal.SIGINT,
             timeout: float = 10.0) -> int:
        """Send ``sig`` and return the exit code (kill and fail if it does not exit)."""
        code = self.children.stop(proc, ((sig, timeout),))
        if code is None:
            proc.kill()
            proc.wait()
            pytest.fail(f'process did not exit {timeout} s after signal {sig}:\n'
                        + self.log(proc)[-3000:])
        return code

    def kill_all(self) -> None:
        """SIGKILL every process still running."""
        self.children.kill_all()


@pytest.fixture
def processes(tmp_path: Path, ros_domain_id: int) -> Iterator[Processes]:
    """A :class:`Processes` whose children inherit the test's domain and are killed after."""
    procs = Processes(tmp_path)
    try:
        yield procs
    finally:
        procs.kill_all()


def read_mcap_prefix(path: Path) -> tuple[list[tuple[str, object, object]],
                                          dict[str, dict[str, str]], bool]:
    """Read an MCAP file front to back as far as it goes (a killed recorder's file).

    Returns ``(messages, metadata, complete)``: ``(topic, mcap Message, decoded message)``
    of every complete chunk (``mcap.reader.NonSeekingReader`` with the ``mcap_ros2``
    decoder), metadata records by name, and whether the footer was reached.
    """
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    from mcap.records import Footer, Metadata
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory

    errors = (McapError, EOFError, ValueError, struct.error)
    messages: list[tuple[str, object, object]] = []
    with open(path, 'rb') as f:
        reader = NonSeekingReader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        try:
            for _schema, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=False):
                messages.append((channel.topic, message, decoded))
        except errors:
            pass
    metadata: dict[str, dict[str, str]] = {}
    complete = False
    with open(path, 'rb') as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    complete = True
        except errors:
            pass
    return messages, metadata, complete


@pytest.fixture
def mcap_prefix() -> Callable[[Path], tuple[list[tuple[str, object, object]],
                                           dict[str, dict[str, str]], bool]]:
    """:func:`read_mcap_prefix`, as a fixture."""
    return read_mcap_prefix
