#!/usr/bin/env bash
# Create (or update) .venv-peer-crocoddyl: crocoddyl 3.1.0 on pin 3.8.0, the environment of
# the BoxFDDP peer (scripts/peers/crocoddyl_ur5.py). It is not the package's environment
# (.venv has pin 4.1.0) and i2c_ros is not installed in it.
#   scripts/peers/setup-crocoddyl.sh
# Idempotent: nothing is done while the venv's stamp is newer than the requirements.
# uv installs when the main venv has it (.venv/bin/uv or `python -m uv`), else pip; both
# from pip's configured indexes (scripts/pip_indexes.py hands them to uv).
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=${PEER_VENV:-.venv-peer-crocoddyl}
python=${PYTHON:-python3}
reqs=scripts/peers/requirements-crocoddyl.txt
stamp="$venv/.peer-installed"
if [ -f "$stamp" ] && [ -z "$(find "$reqs" "$0" -newer "$stamp" 2>/dev/null)" ]; then
  exit 0
fi
if [ ! -x "$venv/bin/python" ]; then
  "$python" -m venv "$venv"
fi
echo '*' > "$venv/.gitignore"  # the venv is never part of the repository
main=${MAIN_VENV:-.venv}
uv=()
if [ -x "$main/bin/uv" ]; then
  uv=("$main/bin/uv")
elif [ -x "$main/bin/python" ] && "$main/bin/python" -m uv --version >/dev/null 2>&1; then
  uv=("$main/bin/python" -m uv)
fi
if [ "${#uv[@]}" -gt 0 ]; then
  read -r -a indexes <<< "$("$main/bin/python" scripts/pip_indexes.py)"
  "${uv[@]}" pip install -q --python "$venv/bin/python" --index-strategy unsafe-best-match \
    "${indexes[@]}" -r "$reqs"
else
  "$venv/bin/python" -m pip install --disable-pip-version-check -q -r "$reqs"
fi
"$venv/bin/python" -c 'import crocoddyl, pinocchio; print("crocoddyl", crocoddyl.__version__, "pin", pinocchio.__version__)'
touch "$stamp"
