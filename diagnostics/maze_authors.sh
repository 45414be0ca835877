#!/usr/bin/env bash
# The authors' maze's diagnostics, after its campaign (suites/maze-authors.toml): the authors' protocol (100 train
# layouts) for every finished 473k run whose final row lacks it (runs made before `final_eval_train_episodes`),
# and the level swap on seed 0 of each PEAR run, into
# results/diagnostics/maze-authors/ (each file written complete or not at all, skipped where it exists); then
# its table (diagnostics/maze_authors_table.py).
#
#   bash diagnostics/maze_authors.sh RUNS_DIR      e.g. ../campaign-REV/runs/maze-authors
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:?usage: maze_authors.sh RUNS_DIR}
out=results/diagnostics/maze-authors
mkdir -p "$out"
shopt -s nullglob
finished=(); train10=()
for dir in "$runs"/*-maze-473k-s* "$runs"/*-maze-full-episode-473k-s* "$runs"/*-maze-paper-s*; do
  [ -d "results/maze-authors/$(basename "$dir")" ] && finished+=("$(basename "$dir")")  # gathered: finished
done
[ ${#finished[@]} -eq 0 ] || mapfile -t train10 < <(.venv/bin/python diagnostics/maze_authors_table.py \
  --lacking-train100 "${finished[@]}")
[ ${#train10[@]} -eq 0 ] || bash diagnostics/authors_protocol.sh "$runs" "$out" "${train10[@]}"
for run in "${finished[@]}"; do
  case $run in pear-irl-*-s0|pear-bc-*-s0) ;; *) continue ;; esac
  dest="$out/level_swap_$run.json"
  [ -f "$dest" ] && continue
  .venv/bin/python diagnostics/level_swap.py "$runs/$run" --episodes 30 --split test \
    --modes agent,expert-subgoals,goal-subgoals,expert --json "$dest.tmp" > /dev/null
  mv "$dest.tmp" "$dest"
done
.venv/bin/python diagnostics/maze_authors_table.py --out "$out/table.md"
