#!/usr/bin/env bash
# Run the test suite in .venv. With no arguments: the tests that start no ROS nodes on every
# core (pytest-xdist, one test file per worker at a time), then the tests marked `ros` one
# at a time, since their timing checks assume nothing else runs beside their nodes. With
# arguments: one pytest run of those. pytest's exit code 5 ("no tests collected") is a
# failure; an interrupted or misconfigured first part (exit 2, 3 or 4) skips the second.
# I2C_ROS_PYTEST replaces the pytest command (test/test_run_tests.py uses a stand-in).
set -uo pipefail
cd "$(dirname "$0")/.."
trap 'exit 130' INT
read -r -a pytest <<< "${I2C_ROS_PYTEST:-.venv/bin/python -m pytest}"
run() {
  "${pytest[@]}" "$@"
  local rc=$?
  if [ "$rc" = 5 ]; then
    echo "error: pytest collected no tests ($*)" >&2
    return 1
  fi
  return "$rc"
}
if [ "$#" -gt 0 ]; then
  run "$@"
  exit $?
fi
workers=${I2C_ROS_TEST_WORKERS:-$(nproc)}
run -m "not ros" -n "$workers" --dist loadfile
first=$?
case "$first" in
  2|3|4) exit "$first" ;;
esac
run -m ros
second=$?
if [ "$first" != 0 ]; then
  exit "$first"
fi
exit "$second"
