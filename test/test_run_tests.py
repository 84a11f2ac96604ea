"""``scripts/run-tests.sh`` (what ``make test`` and ``.ci/run`` call): a run that collects no
tests fails (pytest reports it with exit code 5), and the whole suite's two parts (the
tests that start no ROS nodes in parallel, then the ``ros`` tests one at a time) combine
their exit codes; the two-part runs use a stand-in for pytest that logs its arguments."""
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


@pytest.mark.parametrize(('first', 'second', 'code', 'parts'), [
    (0, 0, 0, 2), (1, 0, 1, 2), (0, 1, 1, 2), (5, 0, 1, 2), (0, 5, 1, 2), (1, 5, 1, 2),
    (2, 0, 2, 1), (4, 0, 4, 1),
])
def test_the_whole_suite_runs_both_parts_and_fails_if_either_does(tmp_path, first, second,
                                                                  code, parts):
    stand_in = tmp_path / 'pytest'
    stand_in.write_text(STAND_IN)
    stand_in.chmod(0o755)
    log = tmp_path / 'log'
    env = {**os.environ, 'I2C_ROS_PYTEST': str(stand_in), 'LOG': str(log),
           'FIRST': str(first), 'SECOND': str(second), 'I2C_ROS_TEST_WORKERS': '2'}
    out = subprocess.run(['scripts/run-tests.sh'], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == code, out.stderr
    calls = log.read_text().splitlines()
    assert len(calls) == parts
    assert calls[0] == '-m not ros or startup -n 2 --dist loadfile'
    if parts == 2:
        assert calls[1] == '-m ros and not startup'
    assert ('collected no tests' in out.stderr) == (5 in (first, second)[:parts])
