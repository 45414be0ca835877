#!/usr/bin/env bash
# LeRobot support (`pear dataset convert --to lerobot`, `pear collect --format hdf5,lerobot`, and reading a
# LeRobot dataset back with `--to hdf5`) in a second virtual environment, .venv-lerobot.
#
# Why a second venv: LeRobot 0.5+ needs Python >= 3.12 and pins torch < 2.12, while the project's own venv is
# Python 3.11 with torch 2.13 (CPU). The export runs `python -m pear.data.lerobot` in this venv, which holds
# LeRobot's real writer and loader plus this project installed with --no-deps (so that the demo files are read
# by the project's one reader, pear.data.hdf5, needing only h5py and numpy). The main venv never imports LeRobot.
#
# Usage: scripts/install_lerobot.sh            (PYTHON312=/path/to/python3.12 to choose the interpreter)
# Result: .venv-lerobot/bin/python, found by pear automatically (or point PEAR_LEROBOT_PYTHON at another one).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${PEAR_LEROBOT_VENV:-.venv-lerobot}"
LEROBOT_SPEC="lerobot[dataset]==0.6.1"

is_312() { "$1" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)' >/dev/null 2>&1; }

PY=""
candidates=("${PYTHON312:-}" python3.12 python3.13)
if command -v pyenv >/dev/null 2>&1; then
  candidates+=("$(pyenv root)"/versions/3.12*/bin/python "$(pyenv root)"/versions/3.13*/bin/python)
fi
candidates+=("$HOME"/.pyenv/versions/3.12*/bin/python "$HOME"/.pyenv/versions/3.13*/bin/python)
for c in "${candidates[@]}"; do
  [ -n "$c" ] || continue
  if command -v "$c" >/dev/null 2>&1 && is_312 "$c"; then PY="$c"; break; fi
done
if [ -z "$PY" ]; then
  echo "error: LeRobot needs Python >= 3.12; none found (set PYTHON312=/path/to/python3.12)" >&2
  exit 2
fi

[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
# pip's chatter (warnings of the editable build) is shown only when a step fails
pip_quiet() { local log; log=$("$VENV/bin/python" -m pip install -q "$@" 2>&1) || { echo "$log" >&2; return 1; }; }
pip_quiet --upgrade pip
pip_quiet "$LEROBOT_SPEC" h5py "filelock>=3.12"  # filelock: the output locks of pear.outputs
pip_quiet --no-deps -e .
"$VENV/bin/python" -c "import lerobot, h5py, pear.data.lerobot; print('lerobot venv:', '$VENV', '| lerobot', lerobot.__version__)"
