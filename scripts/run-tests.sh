#!/usr/bin/env bash
# Run the test suite in .venv. With no arguments: first the solver's numba kernels are
# compiled once (a table1 --quick and a covariance run; a fresh clone has no cache, and
# every worker and every process a test starts would otherwise compile the same kernels
# at the same time; a failure there only costs time, the tests report it), then the tests
# that start no ROS nodes, with the `startup` ones (nodes that stop at start-up: no closed
# loop, no timing check), on every core (pytest-xdist, one test file per worker at a
# time), then the other tests marked `ros` one at a time, since their timing checks assume
# nothing else runs beside their nodes. With arguments: one pytest run of those. pytest's
# exit code 5 ("no tests collected") is a failure; an interrupted or misconfigured first
# part (exit 2, 3 or 4) skips the second. I2C_ROS_PYTEST replaces the pytest command
# (test/test_run_tests.py uses a stand-in) and skips the compilation.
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
compile_kernels() {
  local dir rc
  dir=$(mktemp -d) || return 0
  .venv/bin/python -m i2c_ros.cli table1 --quick --workers 1 --out "$dir/table1" \
    > "$dir/log" 2>&1 && .venv/bin/python -m i2c_ros.cli covariance --json >> "$dir/log" 2>&1
  rc=$?
  if [ "$rc" != 0 ]; then
    echo "note: compiling the kernels first failed (exit $rc); the tests compile them" >&2
  fi
  rm -rf "$dir"
}
if [ "$#" -gt 0 ]; then
  run "$@"
  exit $?
fi
if [ -z "${I2C_ROS_PYTEST:-}" ]; then
  compile_kernels
fi
workers=${I2C_ROS_TEST_WORKERS:-$(nproc)}
run -m "not ros or startup" -n "$workers" --dist loadfile
first=$?
case "$first" in
  2|3|4) exit "$first" ;;
esac
run -m "ros and not startup"
second=$?
if [ "$first" != 0 ]; then
  exit "$first"
fi
exit "$second"
