#!/usr/bin/env bash
# Rebuild every committed report under results/reports/ from its run folders, then the page that links them
# (results/reports/index.html). Run from the repository root: bash scripts/reports.sh [NAME...] (default: all).
set -euo pipefail
cd "$(dirname "$0")/.."
PEAR=${PEAR:-.venv/bin/pear}
shopt -s nullglob
# PEAR in its three cuts of the demos: one segment (the cpu preset: relabel-modes' single runs), the window of c
# steps of the authors' code (paper-table's runs) and adaptive relabeling (relabel-modes' adaptive runs); the
# reports name each from its runs' config
cpu_pear="results/paper-table $(echo results/relabel-modes/pear-{irl,bc}-*-single-s* results/relabel-modes/pear-{irl,bc}-*-adaptive-s*)"
# the rope with start and goal drawn apart (rope-v2): its PEAR runs beside the others', its baselines beside theirs
rope2_pear="$(echo results/rope-v2/pear-{irl,bc}-rope-s*)"
# the authors' maze (maze-v1) at the paper's 473k env steps likewise (its 150k switch runs have their own table)
maze1_pear="$(echo results/maze-authors/pear-{irl,bc}-maze-{,full-episode-}473k-s*)"
# and its runs with the relabelled goals in the normalisers' statistics (norm_goals=relabelled), where they exist
maze1_goals="$(echo results/maze-goal-norm/*-s*)"
declare -A RUNS=(
  [paper-table]="$cpu_pear $rope2_pear $maze1_pear"
  [baselines]="$cpu_pear $(echo results/rope-v2/*-rope-s* results/maze-authors/*-maze-{{,full-episode-}473k,paper}-s*) $maze1_goals results/baselines"
  [ablations]="$(echo results/paper-table/pear-{irl,bc}-{maze-v0,pick}-s* results/baselines/{rpl,hac,bc,flat}-{maze-v0,pick}-s*) results/ablations"
  [paper-preset]="$(echo results/paper-table/pear-{irl,bc}-pick-s*) results/paper-preset results/preset-pairs"
  [diagnostics]="results/diagnostics/cpu-preset results/diagnostics/maze results/diagnostics/pick"
  [relabel-modes]="$(echo results/paper-table/pear-{irl,bc}-{maze-v0,pick,bin,hollow,rope-v1,kitchen}-s*) results/relabel-modes"
)
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(paper-table baselines ablations paper-preset diagnostics relabel-modes)
for name in "${names[@]}"; do
  [ -n "${RUNS[$name]+x}" ] || { echo "error: no report named $name (choose: ${!RUNS[*]})" >&2; exit 2; }
  [ "$name" != relabel-modes ] || [ -d results/relabel-modes ] || { echo "$name: no runs yet, skipped"; continue; }
  # shellcheck disable=SC2086  # the run lists are word lists
  rm -rf "results/reports/$name"  # a figure the new report no longer draws must not linger (git has the old one)
  $PEAR report ${RUNS[$name]} --out "results/reports/$name" --catalogue --json > /dev/null
  echo "results/reports/$name"
done
# the authors' maze's own table (both protocols, its curves at 150k and 300k, the full-episode switch, the level swap)
if [ -d results/maze-authors ]; then
  mkdir -p results/diagnostics/maze-authors
  .venv/bin/python diagnostics/maze_authors_table.py --out results/diagnostics/maze-authors/table.md
fi
# the findings and tables README.md and results/README.md embed (between <!-- NAME: FILE --> and
# <!-- /NAME -->) follow their files
.venv/bin/python - <<'PY'
import re
from pathlib import Path

embed = lambda m: f"<!-- {m[1]}: {m[2]} -->\n{Path(m[2]).read_text()}<!-- /{m[1]} -->"  # noqa: E731
for readme in (Path("README.md"), Path("results/README.md")):
    readme.write_text(re.sub(r"<!-- ([\w-]+): (\S+) -->\n.*?<!-- /\1 -->", embed, readme.read_text(), flags=re.S))
PY
