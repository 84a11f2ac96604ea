#!/usr/bin/env bash
# Create (or update) the local virtual environment .venv with i2c_ros and its dependencies.
#   scripts/setup-venv.sh          runtime dependencies
#   scripts/setup-venv.sh --test   runtime and test dependencies, and the optional MuJoCo
#                                  plant (requirements/mujoco.txt) so its tests run
# Where a system ROS 2 Jazzy is sourced (ROS_DISTRO=jazzy, rclpy importable), the venv sees
# it through --system-site-packages and the ROS 2 wheels from the package index are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=.venv
uv_version=0.13.15
python=${PYTHON:-python3}
system_ros=0
if [ "${ROS_DISTRO:-}" = "jazzy" ] && "$python" -c 'import rclpy' 2>/dev/null; then
  system_ros=1
fi
with_tests=0
if [ "${1:-}" = --test ]; then
  with_tests=1
fi
stamp="$venv/.i2c_ros-installed-$with_tests"
inputs=(requirements/base.txt requirements/ros-jazzy.txt requirements/test.txt
        requirements/mujoco.txt setup.py)
if [ -f "$stamp" ] && [ -z "$(find "${inputs[@]}" -newer "$stamp" 2>/dev/null)" ]; then
  exit 0
fi
if [ ! -x "$venv/bin/python" ]; then
  if [ "$system_ros" = 1 ]; then
    "$python" -m venv --system-site-packages "$venv"
  else
    "$python" -m venv "$venv"
  fi
fi
pip=("$venv/bin/python" -m pip install --disable-pip-version-check -q)
"${pip[@]}" --upgrade pip setuptools wheel
reqs=(-r requirements/base.txt)
if [ "$system_ros" = 0 ]; then
  reqs+=(-r requirements/ros-jazzy.txt)
fi
if [ "$with_tests" = 1 ]; then
  reqs+=(-r requirements/test.txt -r requirements/mujoco.txt)
fi
# uv installs the same pinned requirements from the same indexes as pip, in a tenth of the
# time; where it cannot be installed or fails, pip does it (I2C_ROS_PIP_ONLY=1: pip only).
if [ -z "${I2C_ROS_PIP_ONLY:-}" ] && "${pip[@]}" "uv==$uv_version" 2>/dev/null; then
  read -r -a indexes <<< "$("$venv/bin/python" scripts/pip_indexes.py)"
  if ! "$venv/bin/python" -m uv pip install -q --python "$venv/bin/python" --compile-bytecode \
      --index-strategy unsafe-best-match "${indexes[@]}" "${reqs[@]}"; then
    echo "note: uv could not install the requirements; pip installs them" >&2
    "${pip[@]}" "${reqs[@]}"
  fi
else
  "${pip[@]}" "${reqs[@]}"
fi
"${pip[@]}" --no-deps -e .
touch "$stamp"
