#!/usr/bin/env bash
# The issue-5 learning runs: cpu preset, seed 0 (and 1 on the default maze), PEAR-BC and PEAR-IRL on pick and maze (the default env:
# random maze goals), and on maze with the authors' fixed start and goal corners (goal_mode=fixed, the
# setting of the reference curves in SPEC §6), one torch thread each. Demos are collected first when missing;
# training reads the env options from the demo file. Each run's metrics.jsonl and config.json are copied
# to results/<run>/ with env.json, and `pear report` draws them.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1
PEAR=${PEAR:-.venv/bin/pear}
for env in pick maze; do
  [ -f "data/${env}_demos.h5" ] || $PEAR collect --env "$env" --episodes 100 --out "data/${env}_demos.h5" --seed 0
done
[ -f data/maze_fixed_demos.h5 ] || $PEAR collect --env maze --episodes 100 --set goal_mode=fixed \
    --out data/maze_fixed_demos.h5 --seed 0
# algo env demo-file seed run-name
for run in "pear-bc pick pick 0 pear-bc-pick-s0" "pear-bc maze maze 0 pear-bc-maze-s0" \
           "pear-irl pick pick 0 pear-irl-pick-s0" "pear-irl maze maze 0 pear-irl-maze-s0" \
           "pear-bc maze maze_fixed 0 pear-bc-maze-fixed-s0" "pear-irl maze maze_fixed 0 pear-irl-maze-fixed-s0" \
           "pear-bc maze maze 1 pear-bc-maze-s1" "pear-irl maze maze 1 pear-irl-maze-s1"; do
  set -- $run
  out="runs/$5"
  if [ -f "$out/checkpoint.pt" ]; then resume=--resume; else resume=; fi
  /usr/bin/time -f "$5: %e s" $PEAR train --algo "$1" --env "$2" --seed "$4" --preset cpu \
      --demos "data/$3_demos.h5" --out "$out" $resume
  mkdir -p "results/$5"
  cp "$out/metrics.jsonl" "$out/config.json" "$out/env.json" "results/$5/"
done
$PEAR report results --out results/report
