#!/usr/bin/env bash
# Long training campaigns, each a list of `pear train` jobs run from one fixed commit.
#
#   bash scripts/campaign.sh SUITE [REV]     e.g.  bash scripts/campaign.sh paper-table
#
# SUITE is one of the job lists below (paper-table, paper-table-attempts, paper-preset, preset-pairs,
# baselines, ablations, relabel-modes); REV a commit (default HEAD). The commit is checked out in its own git worktree with
# its own .venv (edits in progress here cannot reach a running job), demos are collected there with
# `pear collect` (100 train-split demos per env the suite trains on, seed 0, and the sub-optimal files the
# ablations name), and the jobs run JOBS at a time (default 2, one torch thread each; JOBS=1 gives the one
# job both threads), with --preset cpu, but for the paper-preset suite: --preset paper, one job alone. A
# job whose run folder holds a finished run is skipped, a killed one is continued with --resume. As soon as
# a job finishes, its config.json, env.json, metrics.jsonl, provenance.json, demos.json and demo0.json (where
# the trainer wrote it) are copied to
# results/SUITE/<algo>-<env>[-<variant>]-s<seed>/ of this checkout and committed (that path only). Rerun the
# same command to continue after a kill or on a fresh machine: harvested runs are skipped. CAMPAIGN_UNTIL
# (a time `date -d` reads, e.g. 08:10) starts no job after it and lets the running ones finish, so that a
# machine with a time limit ends with committed runs, not killed ones.
{  # read whole before it runs: an edit of this file cannot reach a running campaign
set -euo pipefail
MAIN=$(cd "$(dirname "$0")/.." && pwd)
SUITE=${1:?usage: campaign.sh SUITE [REV]}
REV=$(git -C "$MAIN" rev-parse --verify "${2:-HEAD}^{commit}")
WT=${CAMPAIGN_WORKTREE:-$MAIN/../campaign-${REV:0:12}}
JOBS=${JOBS:-2}
UNTIL=$( [ -z "${CAMPAIGN_UNTIL:-}" ] || date -d "$CAMPAIGN_UNTIL" +%s 2>/dev/null) || {
  echo "error: CAMPAIGN_UNTIL=$CAMPAIGN_UNTIL is not a time (e.g. 08:10, or 2026-12-22 08:10)" >&2; exit 2; }
PRESET=cpu
ENVS="pick maze bin hollow rope kitchen"
# adaptive relabeling's threshold in steps of reach (why this value: docs/learning.md), with no window cap
REACH=20

# --- the suites: one job per line, "env algo seed variant demos [pear-train arguments]"; variant "-" for
# the preset itself, demos "-" for data/<env>_demos.h5 (else data/<demos>_demos.h5)
suite_paper_table() {  # seed-major, so every cell gets a first seed early
  for seed in 0 1 2; do for env in $ENVS; do for algo in pear-irl pear-bc; do
    echo "$env $algo $seed - -"
  done; done; done
}

BASELINES="bc rpl hac raps dac hier hier-neg flat"  # plain BC first: the floor every other is read against
suite_baselines() {  # the paper's comparison: 3 seeds on pick and maze, 1 on the others; seed-major,
  for seed in 0 1 2; do for env in $ENVS; do for algo in $BASELINES; do  # so every env gets a seed early
    case "$env/$seed" in pick/*|maze/*|*/0) ;; *) continue ;; esac
    [ "$algo/$env" = raps/rope ] || echo "$env $algo $seed - -"  # the rope has no primitives
  done; done; done
}

suite_ablations() {  # the paper's appendix ablations, maze first, one seed each (a second at the end)
  for env in maze pick; do
    for algo in pear-irl-no-margin pear-bc-no-margin pear-rpl hac-demos hbc her-bc; do echo "$env $algo 0 - -"; done
    for q in -5 -10 -13 -14; do echo "$env pear-irl 0 qthresh$q - --set q_thresh=$q --set relabel_normalize=false"; done
    for p in 1000 5000 20000; do echo "$env pear-irl 0 p$p - --set repopulate_every=$p"; done
    for k in 3 5 10; do echo "$env pear-rpl 0 window$k - --set window=$k"; done
    for psi in 0.005 0.02 0.1; do echo "$env pear-irl 0 psi$psi - --set psi=$psi"; done
    for n in 10 30; do echo "$env pear-irl 0 demos$n - --set n_demos=$n"; done
    for f in 25 50; do echo "$env pear-irl 0 noisy$f ${env}_noisy$f"; done
  done
  # a second seed where seed 0's effect lies within the preset's seed spread
  for algo in pear-irl-no-margin pear-bc-no-margin pear-rpl hac-demos her-bc; do echo "maze $algo 1 - -"; done
  for algo in pear-irl-no-margin pear-rpl; do echo "pick $algo 1 - -"; done
  # pick's seed spread is wide: a second seed where one alone lies far above it (the paper's psi among them)
  for psi in 0.005 0.1; do echo "pick pear-irl 1 psi$psi - --set psi=$psi"; done
  # and where it lies outside the span: the finest and the coarsest cuts of a demo into subgoals
  for q in -5 -10; do echo "pick pear-irl 1 qthresh$q - --set q_thresh=$q --set relabel_normalize=false"; done
  for k in 3 10; do echo "pick pear-rpl 1 window$k - --set window=$k"; done
}

suite_paper_table_attempts() {  # principled attempts where a paper-table cell falls short, seed 0 each
  echo "bin pear-irl 0 psihigh0.2 - --set psi_high=0.2"  # a stronger GAIL term at the failing high level
  echo "bin pear-irl 0 ilhighbc - --set il_high=bc"      # behaviour cloning at the high level, GAIL below
  echo "hollow pear-irl 0 ilhighbc - --set il_high=bc"
  # the low level fails on rope and kitchen: is it the step budget? (the most a run alone may take)
  echo "rope pear-bc 0 steps100k - --set steps=100000 --set eval_every=10000"
  echo "kitchen pear-bc 0 steps400k - --set steps=400000 --set eval_every=40000"
  for seed in 1 2; do echo "bin pear-irl $seed ilhighbc - --set il_high=bc"; done  # seed 0 gained: is it the seed?
}

suite_relabel_modes() {  # the three ways to cut a demo into subgoals; the fixed window is the paper table
  local adaptive="--set relabel_reach=$REACH --set relabel_window=-1"
  for seed in 0 1 2; do for env in pick maze bin hollow; do for algo in pear-irl pear-bc; do
    echo "$env $algo $seed adaptive - $adaptive"; done; done
    [ "$seed" = 0 ] && for env in pick maze bin hollow; do echo "$env pear-irl 0 single - --set relabel=single"; done
  done
  for seed in 1 2; do echo "pick pear-irl $seed single - --set relabel=single"; done
}

suite_paper_preset() {  # the paper's own settings at the paper's length, one run alone on the machine
  for algo in pear-irl pear-bc; do echo "pick $algo 0 - -"; done
}

suite_preset_pairs() {  # what the cpu preset gives up on pick against the paper preset: first its budget,
  local long="--set steps=110000 --set eval_every=10000"  # then one group of the paper's values at a time
  for seed in 0 1 2; do echo "pick pear-irl $seed steps110k - $long"; done
  pair() { echo "pick pear-irl $1 $2 - $long ${*:3}"; }  # seed, variant name, then the paper's values
  pair 0 paperactorloss --set rl_scale=0.001 --set q_normalize=false --set action_l2=0.001 --set psi=0.005
  pair 0 paperbatch --set batch_size=1024 --set expert_fraction=0.125
  pair 0 paperdiscount --set gamma=0.99 --set tau=0.2
  pair 0 papergan --set gan_beta1=0.9
  pair 0 papernorm --set norm_inputs=all
  for seed in 0 1 2; do  # seed 0 of these ended outside the steps110k seeds' range: seeds 1 and 2 tell
    pair $seed paperupdates --set updates_per_episode=10; pair $seed paperonline --set actor_avg=0
    pair $seed papernocap --set relabel_window=-1; done
  pair 0 papernets --set hidden=512,512,512  # the slowest, last
}

case "$SUITE" in
  paper-table) list=suite_paper_table ;;
  paper-table-attempts) list=suite_paper_table_attempts ;;
  paper-preset) list=suite_paper_preset; PRESET=paper; JOBS=1 ;;
  preset-pairs) list=suite_preset_pairs ;;
  baselines) list=suite_baselines ;;
  ablations) list=suite_ablations ;;
  relabel-modes) list=suite_relabel_modes ;;
  *) echo "error: unknown suite $SUITE (choose: paper-table, paper-table-attempts, paper-preset, preset-pairs, baselines, ablations, relabel-modes)" >&2
     exit 2 ;;
esac
THREADS=$(( JOBS >= 2 ? 1 : 2 ))
if [ -n "${CAMPAIGN_LIST:-}" ]; then $list; exit 0; fi  # the jobs only, one per line (the tests check them)

if [ ! -d "$WT" ]; then
  git -C "$MAIN" worktree add --detach "$WT" "$REV"
fi
[ "$(git -C "$WT" rev-parse HEAD)" = "$REV" ] || { echo "error: $WT is not at $REV" >&2; exit 2; }
[ -x "$WT/.venv/bin/pear" ] || (cd "$WT" && bash scripts/install.sh --no-demo)
cd "$WT"
for env in $($list | awk '{print $1}' | sort -u); do  # only the envs the suite's jobs train on
  [ -f "data/${env}_demos.h5" ] || .venv/bin/pear collect --env "$env" --episodes 100 --seed 0 --out "data/${env}_demos.h5"
done
# sub-optimal demos the jobs name, ENV_noisyPCT: that percentage of the episodes with noisy expert actions
noisy=$($list | awk '$5 ~ /_noisy[0-9]+$/ {print $5}' | sort -u)
[ -z "$noisy" ] || .venv/bin/pear collect --help | grep -q -- --noisy-share || {
  echo "error: $(echo $noisy) need a revision whose collect has --noisy-share (${REV:0:12} has not)" >&2; exit 2; }
for demos in $noisy; do
  env=${demos%_noisy*} pct=${demos##*_noisy}
  [ -f "data/${demos}_demos.h5" ] || .venv/bin/pear collect --env "$env" --episodes 100 --seed 0 \
    --noisy-share "$(awk "BEGIN {print $pct / 100}")" --noise-std 0.3 --out "data/${demos}_demos.h5"
done

finished() {  # a run folder whose metrics end with the final evaluation
  [ -f "$1/metrics.jsonl" ] && grep -q '"final": true' "$1/metrics.jsonl"
}

run_job() {  # env algo seed variant demos [pear-train arguments]
  local env=$1 algo=$2 seed=$3 variant=$4 demos=$5; shift 5
  local name="$algo-$env"
  [ "$variant" = - ] || name="$name-$variant"
  name="$name-s$seed"
  local dest="$MAIN/results/$SUITE/$name" src="$WT/runs/$SUITE/$name"
  [ "$demos" = - ] && demos=$env
  finished "$dest" && return 0
  if [ -n "$UNTIL" ] && [ "$(date +%s)" -ge "$UNTIL" ]; then
    echo "$name: not started (past CAMPAIGN_UNTIL)"; return 0; fi
  if ! finished "$src"; then
    local resume=(); [ -f "$src/checkpoint.pt" ] && resume=(--resume)
    .venv/bin/pear train --algo "$algo" --env "$env" --seed "$seed" --preset "$PRESET" --demos "data/${demos}_demos.h5" \
      --set "threads=$THREADS" --out "$src" "${resume[@]}" "$@" < /dev/null > "runs/$SUITE/$name.log" 2>&1 || {
        echo "$name: failed (see $WT/runs/$SUITE/$name.log)" >&2; return 1; }
  fi
  mkdir -p "$dest"
  cp "$src"/{config.json,env.json,metrics.jsonl,provenance.json} "$dest/"
  [ ! -f "$src/demo0.json" ] || cp "$src/demo0.json" "$dest/"  # demo 0's states, for the segments picture
  # what the demo file held (a revision whose trainer does not write it: the same record, from the file)
  if [ -f "$src/demos.json" ]; then cp "$src/demos.json" "$dest/"
  elif ! .venv/bin/pear dataset info --json "data/${demos}_demos.h5" > "$dest/demos.json"; then
    rm -f "$dest/demos.json"; echo "$name: no record of its demo file" >&2; return 1; fi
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

export -f run_job finished
export MAIN SUITE REV WT THREADS PRESET UNTIL
mkdir -p "runs/$SUITE"
$list | xargs -P "$JOBS" -L 1 bash -c 'run_job "$@"' _
exit
}
