"""The private-domain and child-process helper (i2c_ros.ros.processes)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from i2c_ros.ros.processes import (
    ChildProcesses,
    DomainError,
    DomainLock,
    private_ros_env,
    private_ros_environ,
)

IDS = range(500, 503)

HOLDER = r'''
import sys
from pathlib import Path
from i2c_ros.ros.processes import DomainLock
lock = DomainLock(ids=range(500, 502), directory=Path(sys.argv[1]))
print(lock.domain_id, flush=True)
sys.stdin.readline()
'''


@pytest.fixture(autouse=True)
def _no_current_domain(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv('ROS_DOMAIN_ID', raising=False)


def test_locks_never_share_an_id_and_a_released_id_is_free_again(tmp_path: Path) -> None:
    locks = [DomainLock(ids=IDS, directory=tmp_path) for _ in IDS]
    assert sorted(lock.domain_id for lock in locks) == list(IDS)
    assert all(lock.locked for lock in locks)
    with pytest.raises(DomainError, match='500-502'):
        DomainLock(ids=IDS, directory=tmp_path)
    freed = locks[1].domain_id
    locks[1].release()
    locks[1].release()
    assert not locks[1].locked
    with DomainLock(ids=IDS, directory=tmp_path) as again:
        assert again.domain_id == freed and again.locked
    assert not again.locked
    assert DomainLock(ids=IDS, directory=tmp_path).domain_id == freed
    for lock in locks:
        lock.release()


def test_another_process_gets_another_id_and_its_lock_dies_with_it(tmp_path: Path) -> None:
    mine = DomainLock(ids=range(500, 502), directory=tmp_path)
    holder = subprocess.Popen([sys.executable, '-c', HOLDER, str(tmp_path)],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        theirs = int(holder.stdout.readline())
        assert theirs != mine.domain_id and theirs in (500, 501)
        with pytest.raises(DomainError):
            DomainLock(ids=range(500, 502), directory=tmp_path)
        holder.kill()
        holder.wait(timeout=10)
        assert DomainLock(ids=range(500, 502), directory=tmp_path).domain_id == theirs
    finally:
        if holder.poll() is None:
            holder.kill()
            holder.wait()
        mine.release()


def test_the_current_domain_is_skipped_and_a_given_id_is_not_locked(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('ROS_DOMAIN_ID', '500')
    for _ in range(5):
        with DomainLock(ids=range(500, 502), directory=tmp_path) as picked:
            assert picked.domain_id == 501
    given = DomainLock(7, directory=tmp_path)
    assert given.domain_id == 7 and not given.locked
    assert not (tmp_path / '7.lock').exists()


def test_private_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    base = {'PATH': '/bin', 'ROS_STATIC_PEERS': '10.0.0.1', 'ROS_LOCALHOST_ONLY': '1',
            'ROS_DOMAIN_ID': '3'}
    assert private_ros_env(42, base) == {'PATH': '/bin', 'ROS_DOMAIN_ID': '42',
                                         'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    monkeypatch.setenv('ROS_STATIC_PEERS', 'peer')
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    with private_ros_environ(43):
        assert os.environ['ROS_DOMAIN_ID'] == '43'
        assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
        assert 'ROS_STATIC_PEERS' not in os.environ
    assert 'ROS_DOMAIN_ID' not in os.environ
    assert 'ROS_AUTOMATIC_DISCOVERY_RANGE' not in os.environ
    assert os.environ['ROS_STATIC_PEERS'] == 'peer'


STUBBORN = r'''
import os, signal, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
signal.signal(signal.SIGTERM, lambda *_: sys.exit(3))
print('domain', os.environ['ROS_DOMAIN_ID'], 'ready', flush=True)
time.sleep(60)
'''


def _wait_for_output(children: ChildProcesses, proc: subprocess.Popen[bytes],
                     text: str) -> None:
    deadline = time.monotonic() + 20
    while text not in children.log(proc):
        assert proc.poll() is None and time.monotonic() < deadline, children.log(proc)
        time.sleep(0.02)


def test_children_are_stopped_by_escalating_signals(tmp_path: Path) -> None:
    children = ChildProcesses(tmp_path, env=private_ros_env(123))
    assert children.stop_sequence[0][0] == signal.SIGINT
    proc = children.start([sys.executable, '-c', STUBBORN], 'stubborn')
    try:
        _wait_for_output(children, proc, 'ready')
        assert children.log_path(proc) == tmp_path / 'stubborn.log'
        assert 'domain 123 ready' in children.log(proc)
        assert children.stop(proc, ((signal.SIGINT, 0.5),)) is None
        assert proc.poll() is None, 'SIGINT is ignored: still running'
        assert children.stop(proc, ((signal.SIGINT, 0.5), (signal.SIGTERM, 10.0))) == 3
    finally:
        children.kill_all()


def test_leaving_the_block_stops_every_child(tmp_path: Path) -> None:
    quick = ((signal.SIGINT, 0.3), (signal.SIGTERM, 10.0))
    with ChildProcesses(tmp_path, stop_sequence=quick) as children:
        procs = [children.start([sys.executable, '-c', STUBBORN], f'child{i}',
                                env={'ROS_DOMAIN_ID': str(i)}) for i in range(2)]
        for proc in procs:
            _wait_for_output(children, proc, 'ready')
    assert [p.poll() for p in procs] == [3, 3]
    assert [children.log(p).split()[:2] for p in procs] == [['domain', '0'], ['domain', '1']]
    with pytest.raises(OSError):
        ChildProcesses(tmp_path).start([str(tmp_path / 'no-such-program')], 'missing')
