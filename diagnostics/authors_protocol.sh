#!/usr/bin/env bash
# The authors' protocol beside the held-out one: each run's deterministic actor on the 100 train
# configurations (`pear eval --split train --episodes 100`), one JSON per run, skipped where it exists.
#
#   bash diagnostics/authors_protocol.sh RUNS_DIR OUT_DIR RUN...
#
# RUNS_DIR holds the run folders with their checkpoints (a campaign's runs/SUITE), OUT_DIR gets
# train100_RUN.json for each RUN (written under a temporary name and renamed when complete).
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:?usage: authors_protocol.sh RUNS_DIR OUT_DIR RUN...}; out=${2:?usage: authors_protocol.sh RUNS_DIR OUT_DIR RUN...}
shift 2
mkdir -p "$out"
for run in "$@"; do
  dest="$out/train100_$run.json"
  [ -f "$dest" ] && continue
  .venv/bin/pear eval --run "$runs/$run" --split train --episodes 100 --json > "$dest.tmp" && mv "$dest.tmp" "$dest"
done
