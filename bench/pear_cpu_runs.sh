#!/usr/bin/env bash
# The issue-5 learning runs: cpu preset, seed 0, PEAR-BC and PEAR-IRL on pick and maze, one at a time with
# one torch thread (the machine is shared). Demos are collected first when missing. Each run's metrics.jsonl
# and config.json are copied to results/<algo>-<env>-s0/; `pear report` (or bench/plot_results.py) draws them.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1
PEAR=${PEAR:-.venv/bin/pear}
for env in pick maze; do
  [ -f "data/${env}_demos.h5" ] || $PEAR collect --env "$env" --episodes 100 --out "data/${env}_demos.h5" --seed 0
done
for run in "pear-bc pick" "pear-bc maze" "pear-irl pick" "pear-irl maze"; do
  set -- $run
  out="runs/$1-$2-s0"
  if [ -f "$out/checkpoint.pt" ]; then resume=--resume; else resume=; fi
  /usr/bin/time -f "$1 $2: %e s" $PEAR train --algo "$1" --env "$2" --seed 0 --preset cpu \
      --demos "data/$2_demos.h5" --out "$out" $resume
  mkdir -p "results/$1-$2-s0"
  cp "$out/metrics.jsonl" "$out/config.json" "results/$1-$2-s0/"
done
