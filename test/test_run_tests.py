"""``scripts/run-tests.sh`` (what ``make test`` and ``.ci/run`` call) fails a run that
collects no tests, which pytest itself reports with exit code 5."""
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_a_run_that_collects_no_tests_fails():
    out = subprocess.run(['scripts/run-tests.sh', 'test/test_stamps.py', '-k', 'no_such_test',
                          '-p', 'no:cacheprovider'], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 1, out.stdout + out.stderr
    assert 'collected no tests' in out.stderr
    passed = subprocess.run(['scripts/run-tests.sh', 'test/test_stamps.py', '-q',
                             '-p', 'no:cacheprovider'], cwd=ROOT, capture_output=True,
                            text=True, timeout=300)
    assert passed.returncode == 0, passed.stdout + passed.stderr
