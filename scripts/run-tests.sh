#!/usr/bin/env bash
# Run the test suite in .venv. With no arguments: first the solver's numba kernels are
# compiled once (a table1 --quick and a covariance run, side by side; a fresh clone has no
# cache, and every worker and every process a test starts would otherwise compile the same
# kernels at the same time; a failure there only costs time, the tests report it). Then two
# parts at once: the tests marked `ros` (they start ROS nodes and check closed loops) one at
# a time at normal priority, and beside them, at the lowest priority (nice 19), the tests
# that start no ROS nodes with the `startup` ones (nodes that stop at start-up: no closed
# loop, no timing check) on every core (pytest-xdist, one test file per worker at a time).
# The ROS tests leave most of the CPU idle (their nodes wait for states and timers); the
# other part takes only what they leave, as any low-priority load on a robot's computer
# would. Its output follows the ROS part's. I2C_ROS_TEST_SERIAL=1 runs the parts one after
# the other instead. A ROS test that fails is run once more (pytest-rerunfailures, shown as
# R and "rerun" in the summary): their timing checks (rates, latencies, control gaps) meet
# the load of this suite's other part and of the machine; a defect fails both runs. With
# arguments: one pytest run of those. pytest's exit code 5 ("no
# tests collected") is a failure; the exit code is the first part's when it was
# interrupted or misconfigured (2, 3 or 4), else the first failure of the two.
# I2C_ROS_PYTEST replaces the pytest command (test/test_run_tests.py uses a stand-in) and
# skips the compilation.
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
  local dir rc=0
  dir=$(mktemp -d) || return 0
  .venv/bin/python -m i2c_ros.cli table1 --quick --workers 1 --out "$dir/table1" \
    > "$dir/table1.log" 2>&1 &
  local table1=$!
  .venv/bin/python -m i2c_ros.cli covariance --json > "$dir/covariance.log" 2>&1 || rc=$?
  wait "$table1" || rc=$?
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
others=(-m "not ros or startup" -n "$workers" --dist loadfile)
ros=(-m "ros and not startup" --reruns 1 --reruns-delay 1)
if [ -n "${I2C_ROS_TEST_SERIAL:-}" ]; then
  run "${others[@]}"
  first=$?
  case "$first" in
    2|3|4) exit "$first" ;;
  esac
  run "${ros[@]}"
  second=$?
else
  log=$(mktemp)
  ( renice -n 19 -p "$BASHPID" > /dev/null; run "${others[@]}" ) > "$log" 2>&1 &
  background=$!
  trap 'pkill -INT -P "$background"; kill "$background" 2> /dev/null; rm -f "$log"; exit 130' INT
  run "${ros[@]}"
  second=$?
  wait "$background"
  first=$?
  echo "---- the tests that start no ROS nodes (run beside the ROS tests, nice 19) ----"
  cat "$log"
  rm -f "$log"
  case "$first" in
    2|3|4) exit "$first" ;;
  esac
fi
if [ "$first" != 0 ]; then
  exit "$first"
fi
exit "$second"
