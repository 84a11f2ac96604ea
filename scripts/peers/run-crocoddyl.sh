#!/usr/bin/env bash
# crocoddyl's BoxFDDP against i2c and the project's iLQR on the UR5 reach (docs/results/limits.md,
# "Peer: crocoddyl BoxFDDP"):
#   scripts/peers/run-crocoddyl.sh [TASK_ARGS_JSON [OUT_DIR]]
# e.g. scripts/peers/run-crocoddyl.sh '{"joint_limits": false}'. The task's numbers are
# exported from the package's environment (.venv), solved in the peer's
# (.venv-peer-crocoddyl, made here if missing), and the plan is scored by the project's
# rollouts beside i2c's and iLQR's; OUT_DIR (default .venv-peer-crocoddyl/results) keeps
# task.json, peer.json, ilqr.json and evaluation.json, which is also printed.
set -euo pipefail
cd "$(dirname "$0")/../.."
args=${1:-'{}'}
out=${2:-.venv-peer-crocoddyl/results}
main=${MAIN_VENV:-.venv}/bin/python
scripts/peers/setup-crocoddyl.sh
mkdir -p "$out"
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
"$main" scripts/peers/export_task.py ur5_reach "$args" > "$out/task.json"
.venv-peer-crocoddyl/bin/python scripts/peers/crocoddyl_ur5.py "$out/task.json" > "$out/peer.json"
"$main" scripts/peers/evaluate_peer.py "$out/peer.json" --save-ilqr "$out/ilqr.json" \
  > "$out/evaluation.json"
cat "$out/evaluation.json"
