#!/usr/bin/env bash
# The smoke subset on another MuJoCo release than the default install's (CI runs it on the other supported
# major): a venv of its own with that MuJoCo, then collect, a 1k-step training, a held-out evaluation and the
# env benchmark. bash scripts/smoke_mujoco.sh [VERSION] (default 3.11.0).
set -euo pipefail
cd "$(dirname "$0")/.."
VERSION=${1:-3.11.0}
VENV=.venv-mujoco-$VERSION
PY="${PYTHON:-python3}"
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
"$VENV/bin/python" -m pip install -q torch==2.13.0 2>&1 | grep -v "is ignored" || true
"$VENV/bin/python" -m pip install -q "mujoco==$VERSION" 2>&1 | grep -v "is ignored" || true
"$VENV/bin/python" -m pip install -q -e '.[bench]' 2>&1 | grep -v "is ignored" || true
got=$("$VENV/bin/python" -c "import mujoco; print(mujoco.__version__)")
[ "$got" = "$VERSION" ] || { echo "error: the install changed mujoco $VERSION to $got" >&2; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$VENV/bin/pear" collect --env pick --episodes 20 --seed 0 --out "$out/pick.h5" --json > "$out/collect.json"
"$VENV/bin/python" -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['expert_success_rate'] >= 0.95, d" "$out/collect.json"
"$VENV/bin/pear" train --algo pear-bc --env pick --seed 0 --steps 1000 --demos "$out/pick.h5" --out "$out/run" \
  --set eval_every=1000 --set final_eval_episodes=10 > /dev/null
"$VENV/bin/pear" eval --run "$out/run" --split test --episodes 10 --json > /dev/null
"$VENV/bin/pear" bench env --env pick --steps 500 --repeats 3 --json > "$out/bench.json"
"$VENV/bin/python" -c "import json,sys; d=json.load(open(sys.argv[1])); print('mujoco', sys.argv[2], 'smoke: ok; pick ratio to bound', round(d['ratio_to_bound'], 2), '|', d.get('reference_skipped') or 'ratio to FetchPickAndPlace-v4 %.2f' % d['ratio_to_reference'])" "$out/bench.json" "$VERSION"
