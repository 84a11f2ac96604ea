#!/bin/sh
# The figures of docs/results/policy_mode.md: for the pendulum and the cartpole, in
# control_source command and policy, the median of RUNS (default 5) runs of
# `i2c-ros demo --json` (`--runs`), each with the load average before and after every run.
# One JSON object per task and source, appended to OUT (default policy-figures.jsonl).
#
#   scripts/policy-figures.sh [OUT]          # PYTHON=.venv/bin/python by default
#
# Bags go to a temporary directory that is removed at the end. About 20 s per run.
set -eu
OUT=${1:-policy-figures.jsonl}
PYTHON=${PYTHON:-.venv/bin/python}
RUNS=${RUNS:-5}
BAGS=$(mktemp -d)
trap 'rm -rf "$BAGS"' EXIT
for task in pendulum cartpole; do
  for source in command policy; do
    echo "$task, $source: $RUNS runs ($(uptime))" >&2
    "$PYTHON" -m i2c_ros.cli demo --task "$task" --control-source "$source" --runs "$RUNS" \
      --bag "$BAGS/$task-$source.mcap" --json >> "$OUT"
  done
done
echo "wrote $OUT" >&2
