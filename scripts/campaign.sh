#!/usr/bin/env bash
# Long training campaigns, each a list of `pear train` jobs run from one fixed commit.
#
#   bash scripts/campaign.sh SUITE [REV]     e.g.  bash scripts/campaign.sh paper-table
#
# SUITE is one of the job lists below; REV a commit (default HEAD). The commit is checked out in its own
# git worktree with its own .venv (edits in progress here cannot reach a running job), demos are collected
# there with `pear collect` (100 train-split demos per env, seed 0), and the jobs run through `pear sweep`
# (a finished job is skipped, a killed one resumed), JOBS at a time (default 2, one torch thread each; JOBS=1
# gives the one job both threads). As soon as a job finishes, its config.json, env.json, metrics.jsonl and
# provenance.json are copied to results/SUITE/<algo>-<env>-s<seed>/ of this checkout and committed (that
# path only). Rerun the same command to continue after a kill or on a fresh machine: harvested runs are
# skipped.
set -euo pipefail
MAIN=$(cd "$(dirname "$0")/.." && pwd)
SUITE=${1:?usage: campaign.sh SUITE [REV]}
REV=$(git -C "$MAIN" rev-parse --verify "${2:-HEAD}^{commit}")
WT=${CAMPAIGN_WORKTREE:-$MAIN/../campaign-${REV:0:12}}
JOBS=${JOBS:-2}
THREADS=$(( JOBS >= 2 ? 1 : 2 ))
ENVS="pick maze bin hollow rope kitchen"

# --- the suites: one line per job, "env algo seed"; seed-major, so every cell gets a first seed early
suite_paper_table() {
  for seed in 0 1 2; do for env in $ENVS; do for algo in pear-irl pear-bc; do
    echo "$env $algo $seed"
  done; done; done
}

case "$SUITE" in
  paper-table) list=suite_paper_table ;;
  *) echo "error: unknown suite $SUITE (choose: paper-table)" >&2; exit 2 ;;
esac

if [ ! -d "$WT" ]; then
  git -C "$MAIN" worktree add --detach "$WT" "$REV"
fi
[ "$(git -C "$WT" rev-parse HEAD)" = "$REV" ] || { echo "error: $WT is not at $REV" >&2; exit 2; }
[ -x "$WT/.venv/bin/pear" ] || (cd "$WT" && bash scripts/install.sh --no-demo)
cd "$WT"
for env in $ENVS; do
  [ -f "data/${env}_demos.h5" ] || .venv/bin/pear collect --env "$env" --episodes 100 --seed 0 --out "data/${env}_demos.h5"
done

harvested() {  # run folder in results/ with its final row
  [ -f "$1/metrics.jsonl" ] && grep -q '"final": true' "$1/metrics.jsonl"
}

run_job() {  # env algo seed
  local env=$1 algo=$2 seed=$3 name="$2-$1-s$3"
  local dest="$MAIN/results/$SUITE/$name" src="$WT/runs/$SUITE/$name"
  harvested "$dest" && return 0
  .venv/bin/pear sweep --envs "$env" --algos "$algo" --seeds "$seed" --demos "data/{env}_demos.h5" \
    --set "threads=$THREADS" --out "runs/$SUITE" --workers 1 --json > "runs/$SUITE.$name.json" 2>&1 || {
      echo "$name: failed (see $src/sweep.log)" >&2; return 1; }
  mkdir -p "$dest"
  cp "$src"/{config.json,env.json,metrics.jsonl,provenance.json} "$dest/"
  # serialised among the jobs; retried while another git command (an editor's commit) holds the index
  for _ in $(seq 30); do
    if flock "$MAIN/.git/campaign.lock" sh -c 'git -C "$1" add "$2" && git -C "$1" commit -q -m "$3" -- "$2"' _ \
        "$MAIN" "results/$SUITE/$name" "results: $SUITE/$name (campaign at ${REV:0:12})"; then
      echo "$name: done, committed"; return 0
    fi
    sleep 10
  done
  echo "$name: finished but not committed" >&2; return 1
}

export -f run_job harvested
export MAIN SUITE REV WT THREADS
mkdir -p "runs/$SUITE"
$list | xargs -P "$JOBS" -L 1 bash -c 'run_job "$@"' _
