"""``scripts/run-tests.sh`` (what ``make test`` and ``.ci/run`` call): a run that collects no
tests fails (pytest reports it with exit code 5), and the whole suite's two parts (the
``ros`` tests one at a time, beside them the other tests on every core; or one after the
other) combine their exit codes; the two-part runs use a stand-in for pytest that logs its
arguments."""
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STAND_IN = """#!/bin/sh
echo "$*" >> "$LOG"
case "$*" in
  *"not ros"*) exit "$FIRST" ;;
  *) exit "$SECOND" ;;
esac
"""


def test_a_run_that_collects_no_tests_fails():
    out = subprocess.run(['scripts/run-tests.sh', 'test/wire/test_stamps.py', '-k', 'no_such_test',
                          '-p', 'no:cacheprovider'], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 1, out.stdout + out.stderr
    assert 'collected no tests' in out.stderr
    passed = subprocess.run(['scripts/run-tests.sh', 'test/wire/test_stamps.py', '-q',
                             '-p', 'no:cacheprovider'], cwd=ROOT, capture_output=True,
                            text=True, timeout=300)
    assert passed.returncode == 0, passed.stdout + passed.stderr


def _whole_suite(tmp_path: Path, first: int, second: int,
                 **env: str) -> tuple[subprocess.CompletedProcess[str], list[str]]:
    stand_in = tmp_path / 'pytest'
    stand_in.write_text(STAND_IN)
    stand_in.chmod(0o755)
    log = tmp_path / 'log'
    out = subprocess.run(['scripts/run-tests.sh'], cwd=ROOT, capture_output=True, text=True,
                         timeout=60, env={**os.environ, 'I2C_ROS_PYTEST': str(stand_in),
                                          'LOG': str(log), 'FIRST': str(first),
                                          'SECOND': str(second), 'I2C_ROS_TEST_WORKERS': '2',
                                          **env})
    return out, log.read_text().splitlines()


OTHERS = '-m not ros or startup -n 2 --dist loadfile'
ROS = '-m ros and not startup --reruns 1 --reruns-delay 1'


@pytest.mark.parametrize(('first', 'second', 'code'), [
    (0, 0, 0), (1, 0, 1), (0, 1, 1), (5, 0, 1), (0, 5, 1), (1, 5, 1), (2, 0, 2), (4, 1, 4),
])
def test_the_whole_suite_runs_both_parts_at_once_and_fails_if_either_does(tmp_path, first,
                                                                         second, code):
    out, calls = _whole_suite(tmp_path, first, second)
    assert out.returncode == code, out.stdout + out.stderr
    assert sorted(calls) == [OTHERS, ROS]
    assert ('collected no tests' in out.stdout + out.stderr) == (5 in (first, second))


@pytest.mark.parametrize(('first', 'second', 'code', 'parts'), [
    (0, 0, 0, 2), (1, 0, 1, 2), (0, 1, 1, 2), (5, 0, 1, 2), (2, 0, 2, 1), (4, 0, 4, 1),
])
def test_serial_runs_skip_the_ros_part_after_a_broken_first_part(tmp_path, first, second,
                                                                 code, parts):
    out, calls = _whole_suite(tmp_path, first, second, I2C_ROS_TEST_SERIAL='1')
    assert out.returncode == code, out.stderr
    assert calls == [OTHERS, ROS][:parts]
