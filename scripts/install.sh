#!/usr/bin/env bash
# Set up a fresh machine: a virtual environment in .venv with the CPU build of PyTorch and this project,
# then (unless --no-demo) a small end-to-end job on the default environment.
set -euo pipefail
cd "$(dirname "$0")/.."
demo=1
[ "${1:-}" = "--no-demo" ] && demo=0
PY="${PYTHON:-python3}"

# Offscreen rendering (pear render, render tests) needs OSMesa; best effort, never fatal.
if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ] && ! ldconfig -p | grep -q libOSMesa; then
  (apt-get install -y -qq libosmesa6 >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq libosmesa6; } >/dev/null 2>&1) \
    || echo "warning: could not install libosmesa6; rendering tests will be skipped" >&2
fi
# Headless Chromium opens every committed report in the browser test (tests/test_report_browser.py); best effort.
if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ] && ! command -v chromium >/dev/null 2>&1; then
  (apt-get install -y -qq chromium >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq chromium; } >/dev/null 2>&1) \
    || echo "warning: could not install chromium; the reports' browser test will be skipped" >&2
fi

[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip 2>&1 | grep -v "is ignored" || true
# The CPU wheel first: an unpinned torch would pull a multi-GB CUDA build.
.venv/bin/python -m pip install -q torch==2.13.0 2>&1 | grep -v "is ignored" || true
.venv/bin/python -m pip install -q -e '.[test,bench,minari,ray,tensorboard]' 2>&1 | grep -v "is ignored" || true
.venv/bin/python -c "import torch, mujoco, pear.envs; print('installed: torch', torch.__version__, '| mujoco', mujoco.__version__, '| envs', ', '.join(pear.envs.REGISTRY))"

if [ "$demo" = 1 ]; then
  # the main job at a small default (about a minute on 2 cores): demos -> PEAR-BC -> held-out evaluation
  .venv/bin/pear collect --env pick --episodes 20 --seed 0 --out data/quickstart_pick.h5 --overwrite
  .venv/bin/pear dataset info data/quickstart_pick.h5
  rm -rf runs/quickstart
  .venv/bin/pear train --algo pear-bc --env pick --seed 0 --steps 3000 --demos data/quickstart_pick.h5 --out runs/quickstart
  .venv/bin/pear eval --run runs/quickstart --split test --episodes 20
fi
