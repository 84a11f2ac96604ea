"""Private ROS 2 domains and child processes: one helper for the demo, the replay and the tests.

A private graph is a ``ROS_DOMAIN_ID`` that no one else on the machine uses at the same
time, with discovery limited to localhost and no static peers. :class:`DomainLock` picks
the id: it holds an exclusive ``flock`` on ``<tmp>/i2c_ros-ros-domains/<id>.lock`` for an
id from 100-230, so two demos, replays or test runs never share a domain. The lock
belongs to the open file, so it goes away when the holder closes it or dies.

:class:`ChildProcesses` starts children with their output in log files and stops every
one of them on exit: SIGINT first (our nodes finalise their bags on it), then SIGTERM,
then SIGKILL. :func:`wait_for_log` waits for a child's log line (a node saying it is up);
a child that exits first is a :class:`ChildError` with the reason from its log
(:func:`failure_reason`: the node's own ``[FATAL]`` or ``[ERROR]`` line). No ROS imports
here.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO

LOCK_DIRECTORY = Path(tempfile.gettempdir()) / 'i2c_ros-ros-domains'
"""Where the domain lock files live (shared by every i2c_ros process of the machine)."""

DOMAIN_IDS = range(100, 231)
"""The domain ids :class:`DomainLock` picks from."""

CLEARED_VARIABLES = ('ROS_STATIC_PEERS', 'ROS_LOCALHOST_ONLY')
"""Variables a private graph must not inherit (peers elsewhere; the pre-Jazzy switch)."""

STOP_SEQUENCE: tuple[tuple[signal.Signals, float], ...] = (
    (signal.SIGINT, 10.0), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0))
"""Signals :meth:`ChildProcesses.stop` sends, each followed by a wait of that many seconds."""


class DomainError(ValueError):
    """No free domain id (all of :data:`DOMAIN_IDS` are locked)."""


class DomainLock:
    """An exclusive lock on a private ROS domain id (module docstring).

    ``domain_id`` given: that id is used as it is, without a lock (the caller owns it).
    Otherwise the first free id of ``ids`` from a start that differs between processes,
    skipping the current ``ROS_DOMAIN_ID``; raises :class:`DomainError` when all are
    locked. Release with :meth:`release` or by leaving the ``with`` block.
    """

    def __init__(self, domain_id: int | None = None, *, ids: Sequence[int] = DOMAIN_IDS,
                 directory: Path = LOCK_DIRECTORY) -> None:
        self._handle: IO[str] | None = None
        if domain_id is not None:
            self.domain_id = int(domain_id)
            return
        directory.mkdir(parents=True, exist_ok=True)
        current = os.environ.get('ROS_DOMAIN_ID', '')
        start = os.getpid() * 7 + time.monotonic_ns() // 1000
        for i in range(len(ids)):
            candidate = int(ids[(start + i) % len(ids)])
            if current.isdigit() and candidate == int(current):
                continue
            handle = (directory / f'{candidate}.lock').open('w')
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                continue
            self.domain_id, self._handle = candidate, handle
            return
        raise DomainError(f'no free private ROS domain id in {min(ids)}-{max(ids)}')

    @property
    def locked(self) -> bool:
        """Whether this object holds a lock (not for a caller's id, nor after release)."""
        return self._handle is not None

    def release(self) -> None:
        """Release the lock (idempotent)."""
        if self._handle is not None:
            fcntl.flock(self._handle, fcntl.LOCK_UN)
            self._handle.close()
            self._handle = None

    def __enter__(self) -> DomainLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def private_ros_env(domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Return ``base`` (default ``os.environ``) set up for the private graph ``domain_id``.

    Sets ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and drops
    :data:`CLEARED_VARIABLES`.
    """
    env = dict(os.environ if base is None else base)
    env['ROS_DOMAIN_ID'] = str(int(domain_id))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    for name in CLEARED_VARIABLES:
        env.pop(name, None)
    return env


@contextlib.contextmanager
def private_ros_environ(domain_id: int) -> Iterator[None]:
    """Set this process's environment to the private graph ``domain_id`` for a while.

    For an in-process rclpy context, which reads the discovery settings from the
    environment when it is initialised. The previous values are restored on exit.
    """
    wanted = private_ros_env(domain_id, base={})
    names = [*wanted, *CLEARED_VARIABLES]
    saved = {name: os.environ.get(name) for name in names}
    try:
        os.environ.update(wanted)
        for name in CLEARED_VARIABLES:
            os.environ.pop(name, None)
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def tail(path: Path, lines: int = 5) -> str:
    """Return the last ``lines`` lines of a log file joined by ``' | '`` (``''`` if unreadable)."""
    try:
        text = path.read_text(errors='replace').strip().splitlines()
    except OSError:
        return ''
    return ' | '.join(text[-lines:])


class ChildError(RuntimeError):
    """A child did not get where it was waited for: it exited, or its log stayed silent."""


def failure_reason(log: Path) -> str:
    """The node's own last ``[FATAL]``/``[ERROR]`` line, else its last line (or '')."""
    try:
        lines = [ln.strip() for ln in log.read_text(errors='replace').splitlines() if ln.strip()]
    except OSError:
        return ''
    for line in reversed(lines):
        if '[FATAL]' in line or '[ERROR]' in line:
            return line.split(']: ', 1)[-1]
    return lines[-1] if lines else ''


def exited(name: str, proc: subprocess.Popen[bytes], log: Path) -> ChildError:
    """The error for ``proc`` (``name``) having exited early, with the reason from its log."""
    reason = failure_reason(log)
    return ChildError(f'{name} exited early ({proc.returncode})'
                      + (f': {reason}' if reason else '') + f'; log: {log}')


def wait_for_log(proc: subprocess.Popen[bytes], log: Path, text: str, timeout: float,
                 progress: Callable[[float], None] | None = None) -> None:
    """Wait until ``text`` appears in the log of ``proc``; :class:`ChildError` if it exits.

    Also a :class:`ChildError` when ``timeout`` seconds pass first. ``progress`` is called
    with the seconds waited so far at every look (a status line).
    """
    start = time.monotonic()
    deadline = start + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise exited(log.stem, proc, log)
        if text in log.read_text(errors='replace'):
            return
        if progress is not None:
            progress(time.monotonic() - start)
        time.sleep(0.05)
    raise ChildError(f'{log.stem}: no {text!r} after {timeout:.0f} s; see {log}')


class ChildProcesses:
    """Child processes with their output in ``<log_dir>/<name>.log``, all stopped on exit.

    ``env`` is the environment of every child (default ``os.environ``; see
    :func:`private_ros_env`); :meth:`start` may add to it. ``stop_sequence`` is how
    :meth:`stop` and :meth:`stop_all` stop a child unless told otherwise.
    """

    def __init__(self, log_dir: Path, env: Mapping[str, str] | None = None,
                 stop_sequence: Sequence[tuple[int, float]] = STOP_SEQUENCE) -> None:
        self.log_dir = Path(log_dir)
        self.env = dict(os.environ if env is None else env)
        self.stop_sequence = tuple(stop_sequence)
        self.started: list[tuple[str, subprocess.Popen[bytes], Path]] = []

    def start(self, args: Sequence[str], name: str, *, env: Mapping[str, str] | None = None,
              cwd: Path | None = None, new_session: bool = False) -> subprocess.Popen[bytes]:
        """Start ``args`` (stdin from ``/dev/null``, stdout and stderr to the log).

        ``cwd`` defaults to ours. ``new_session`` puts the child in a session of its own,
        so that a Ctrl-C at the terminal reaches only us and we stop the child ourselves.
        Raises ``OSError`` when the program cannot be started.
        """
        log = self.log_dir / f'{name}.log'
        full_env = {**self.env, **(env or {})}
        with log.open('wb') as out:
            proc = subprocess.Popen(list(args), cwd=cwd, env=full_env,
                                    stdout=out, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, start_new_session=new_session)
        self.started.append((name, proc, log))
        return proc

    def log_path(self, proc: subprocess.Popen[bytes]) -> Path:
        """Return the log file of a child started here."""
        for _name, p, log in self.started:
            if p is proc:
                return log
        raise KeyError(f'process {proc.pid} was not started here')

    def log(self, proc: subprocess.Popen[bytes]) -> str:
        """Return the output so far of ``proc``."""
        return self.log_path(proc).read_text(errors='replace')

    def tail(self, proc: subprocess.Popen[bytes], lines: int = 5) -> str:
        """Return the last lines of the output of ``proc`` (see :func:`tail`)."""
        return tail(self.log_path(proc), lines)

    def stop(self, proc: subprocess.Popen[bytes],
             sequence: Sequence[tuple[int, float]] | None = None) -> int | None:
        """Send each signal of ``sequence`` until ``proc`` exits; return its exit code.

        Each signal is followed by a wait of its number of seconds (default
        :attr:`stop_sequence`); returns ``None`` if the child still runs after the whole
        sequence.
        """
        for sig, wait in self.stop_sequence if sequence is None else sequence:
            if proc.poll() is not None:
                break
            try:
                proc.send_signal(sig)
            except ProcessLookupError:
                break
            try:
                proc.wait(timeout=wait)
            except subprocess.TimeoutExpired:
                continue
        return proc.poll()

    def stop_all(self, sequence: Sequence[tuple[int, float]] | None = None
                 ) -> dict[str, int | None]:
        """Stop every child, the last started first; return the exit codes by name."""
        return {name: self.stop(proc, sequence) for name, proc, _ in reversed(self.started)}

    def kill_all(self) -> None:
        """SIGKILL every child still running and reap it."""
        for _name, proc, _log in self.started:
            if proc.poll() is None:
                proc.kill()
                proc.wait()

    def __enter__(self) -> ChildProcesses:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()
        self.kill_all()


__all__ = ['CLEARED_VARIABLES', 'DOMAIN_IDS', 'LOCK_DIRECTORY', 'STOP_SEQUENCE', 'ChildError',
           'ChildProcesses', 'DomainError', 'DomainLock', 'exited', 'failure_reason',
           'private_ros_env', 'private_ros_environ', 'tail', 'wait_for_log']
