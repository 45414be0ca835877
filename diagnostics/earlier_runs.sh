#!/usr/bin/env bash
# The earlier learning runs of results/diagnostics/ (results/investigations.md tells their story): the cpu
# preset as it developed, on pick and on the maze and its observation variants, and the diagnostics that
# chose its values. Each line of the RUNS list is `algo env demo-file seed results-path [extra pear-train
# arguments]`; every run before a preset change carries the --set values of the preset it ran under
# ($PREV_GAIL, $PREV_AVG, $PREV_AUG, and $PREV_CUT on every one). They ran from many revisions of the
# code; a run made again now gives the current code's numbers. results/diagnostics/names.tsv maps their earlier names to these paths.
# The paper table is scripts/campaign.sh's, not this list.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1
PEAR=${PEAR:-.venv/bin/pear}
collect() {  # name env [--set ...]
  local name=$1 env=$2; shift 2
  [ -f "data/${name}_demos.h5" ] || $PEAR collect --env "$env" --episodes 100 --out "data/${name}_demos.h5" --seed 0 "$@"
}
collect pick pick
collect maze maze
collect maze_fixed maze --set goal_mode=fixed
collect maze_gates maze --set obs_mode=gates
collect maze_ego maze --set obs_mode=ego
# the GAIL settings of pick PEAR-IRL before the cpu preset's CPU_ENV_IL (results/README.md, "PEAR-IRL on pick")
PREV_GAIL="--set norm_inputs=all --set gan_beta1=0.9 --set expert_fraction=0.125"
# the runs made before the cpu preset's averaged evaluation actor (actor_avg 0.001, results/README.md)
PREV_AVG="--set actor_avg=0"
# the maze runs made before the cpu preset's eight-fold layout augmentation (augment=dihedral, results/README.md)
PREV_AUG="--set augment=none"
# every run here: the cut before the cpu preset's one segment per demo (adaptive under a window cap of c)
PREV_CUT="--set relabel=adaptive"
# algo env demo-file seed run-name [extra pear-train arguments]
while read -r algo env demo seed name extra; do
  [ -n "$algo" ] || continue
  out="runs/$name"
  if [ -f "$out/checkpoint.pt" ]; then resume=--resume; else resume=; fi
  # shellcheck disable=SC2086  # $extra holds several words
  /usr/bin/time -f "$name: %e s" $PEAR train --algo "$algo" --env "$env" --seed "$seed" --preset cpu \
      --demos "data/${demo}_demos.h5" --out "$out" $PREV_CUT $resume $extra < /dev/null
  mkdir -p "results/$name"
  cp "$out/metrics.jsonl" "$out/config.json" "$out/env.json" "results/$name/"
done <<RUNS
pear-bc pick pick 0 diagnostics/pick/pear-bc-pick-noavg-s0 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-prev-s0 $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-noavg-s0 $PREV_AVG $PREV_AUG
pear-irl maze maze 0 diagnostics/maze/pear-irl-maze-noavg-s0 $PREV_AVG $PREV_AUG
pear-bc maze maze 1 diagnostics/maze/pear-bc-maze-noavg-s1 $PREV_AVG $PREV_AUG
pear-irl maze maze 1 diagnostics/maze/pear-irl-maze-noavg-s1 $PREV_AVG $PREV_AUG
pear-bc maze maze 2 diagnostics/maze/pear-bc-maze-noavg-s2 $PREV_AVG $PREV_AUG
pear-irl maze maze 2 diagnostics/maze/pear-irl-maze-noavg-s2 $PREV_AVG $PREV_AUG
pear-bc maze maze_fixed 0 diagnostics/cpu-preset/pear-bc-maze-fixed-s0 $PREV_AVG $PREV_AUG
pear-irl maze maze_fixed 0 diagnostics/cpu-preset/pear-irl-maze-fixed-s0 $PREV_AVG $PREV_AUG
pear-bc maze maze_gates 0 diagnostics/cpu-preset/pear-bc-maze-gates-s0 $PREV_AVG $PREV_AUG
pear-irl maze maze_gates 0 diagnostics/cpu-preset/pear-irl-maze-gates-s0 $PREV_AVG $PREV_AUG
pear-bc maze maze_gates 1 diagnostics/cpu-preset/pear-bc-maze-gates-s1 $PREV_AVG $PREV_AUG
pear-irl maze maze_gates 1 diagnostics/cpu-preset/pear-irl-maze-gates-s1 $PREV_AVG $PREV_AUG
pear-bc maze maze 0 diagnostics/cpu-preset/pear-bc-maze-reflect-s0 --set augment=reflect $PREV_AVG
pear-irl maze maze 0 diagnostics/cpu-preset/pear-irl-maze-reflect-s0 --set augment=reflect $PREV_AVG
pear-bc maze maze 1 diagnostics/cpu-preset/pear-bc-maze-reflect-s1 --set augment=reflect $PREV_AVG
pear-irl maze maze 1 diagnostics/cpu-preset/pear-irl-maze-reflect-s1 --set augment=reflect $PREV_AVG
pear-bc maze maze 2 diagnostics/cpu-preset/pear-bc-maze-reflect-s2 --set augment=reflect $PREV_AVG
pear-irl maze maze 2 diagnostics/cpu-preset/pear-irl-maze-reflect-s2 --set augment=reflect $PREV_AVG
pear-bc maze maze_gates 0 diagnostics/cpu-preset/pear-bc-maze-gates-reflect-s0 --set augment=reflect $PREV_AVG
pear-irl maze maze_gates 0 diagnostics/cpu-preset/pear-irl-maze-gates-reflect-s0 --set augment=reflect $PREV_AVG
pear-bc maze maze_gates 1 diagnostics/cpu-preset/pear-bc-maze-gates-reflect-s1 --set augment=reflect $PREV_AVG
pear-irl maze maze_gates 1 diagnostics/cpu-preset/pear-irl-maze-gates-reflect-s1 --set augment=reflect $PREV_AVG
pear-bc maze maze_gates 2 diagnostics/cpu-preset/pear-bc-maze-gates-reflect-s2 --set augment=reflect $PREV_AVG
pear-irl maze maze_gates 2 diagnostics/cpu-preset/pear-irl-maze-gates-reflect-s2 --set augment=reflect $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-low-s0 --steps 20000 --set il_high=bc $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-bc pick pick 0 diagnostics/pick/pear-bc-pick-irl-high-s0 --steps 20000 --set il_high=irl $PREV_AVG
pear-bc pick pick 1 diagnostics/pick/pear-bc-pick-noavg-s1 $PREV_AVG
pear-irl pick pick 1 diagnostics/pick/pear-irl-pick-prev-s1 $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-tail7-s0 --steps 20000 --set demo_tail=7 $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-low-tail7-s0 --steps 20000 --set demo_tail=7 --set il_high=bc $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-low-rl01-s0 --steps 20000 --set il_high=bc $PREV_GAIL --set rl_scale=0.1 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-tail7-gp10-s0 --steps 20000 --set demo_tail=7 --set disc_gp=10 $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-low-tail7-gp10-s0 --steps 20000 --set demo_tail=7 --set disc_gp=10 --set il_high=bc $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-irl maze maze 0 diagnostics/maze/pear-irl-maze-fresh-s0 --set train_configs=fresh $PREV_AVG $PREV_AUG
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-fresh-s0 --set train_configs=fresh $PREV_AVG $PREV_AUG
pear-irl maze maze 0 diagnostics/maze/pear-irl-maze-reflect-utd40-s0 --set augment=reflect --set updates_per_episode=40 $PREV_AVG
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-reflect-h3x256-s0 --set augment=reflect --set hidden=256,256,256 $PREV_AVG
pear-irl maze maze 0 diagnostics/maze/pear-irl-maze-reflect-h3x256-s0 --set augment=reflect --set hidden=256,256,256 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-noavg-s0 $PREV_AVG
pear-irl pick pick 1 diagnostics/pick/pear-irl-pick-noavg-s1 $PREV_AVG
pear-irl pick pick 2 diagnostics/pick/pear-irl-pick-noavg-s2 $PREV_AVG
pear-irl pick pick 3 diagnostics/pick/pear-irl-pick-noavg-s3 $PREV_AVG
pear-bc pick pick 2 diagnostics/pick/pear-bc-pick-noavg-s2 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-beta05-s0 --steps 20000 --set norm_inputs=all --set expert_fraction=0.125 --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-beta05-ef05-s0 --steps 20000 --set norm_inputs=all --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-beta05-normdemos-s0 --steps 20000 --set expert_fraction=0.125 --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-beta05-ef05-normdemos-s0 --steps 20000 --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-rl0001-s0 --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-rl0001-tail7-s0 --set rl_scale=0.001 --set demo_tail=7 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-rl001-s0 --set rl_scale=0.01 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-rl005-s0 --set rl_scale=0.05 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-rl01-s0 --set rl_scale=0.1 $PREV_AVG
pear-irl pick pick 1 diagnostics/pick/pear-irl-pick-rl005-s1 --set rl_scale=0.05 $PREV_AVG
pear-irl pick pick 1 diagnostics/pick/pear-irl-pick-rl01-s1 --set rl_scale=0.1 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-100k-s0 --steps 100000 $PREV_AVG
pear-irl pick pick 1 diagnostics/pick/pear-irl-pick-100k-s1 --steps 100000 $PREV_AVG
pear-irl pick pick 2 diagnostics/pick/pear-irl-pick-100k-s2 --steps 100000 $PREV_AVG
pear-irl pick pick 0 diagnostics/pick/pear-irl-pick-rl03-prevgail-s0 $PREV_GAIL $PREV_AVG
pear-bc pick pick 0 diagnostics/pick/pear-bc-pick-irl-settings-s0 --set norm_inputs=demos --set gan_beta1=0.5 --set expert_fraction=0.5 --set rl_scale=0.3 $PREV_AVG
pear-irl maze maze 0 diagnostics/maze/pear-irl-maze-gailfix-s0 --set gan_beta1=0.5 --set expert_fraction=0.5 $PREV_AVG $PREV_AUG
pear-irl maze maze 0 diagnostics/maze/pear-irl-maze-gailfix-normdemos-s0 --set gan_beta1=0.5 --set expert_fraction=0.5 --set norm_inputs=demos $PREV_AVG $PREV_AUG
pear-bc pick pick 0 diagnostics/precision/fp32/pear-bc-pick-s0 --set bf16=false $PREV_AVG
pear-irl pick pick 0 diagnostics/precision/fp32/pear-irl-pick-s0 --set bf16=false $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-bc maze maze 0 diagnostics/precision/bf16/pear-bc-maze-s0 --set bf16=true $PREV_AVG $PREV_AUG
pear-irl maze maze 0 diagnostics/precision/bf16/pear-irl-maze-s0 --set bf16=true $PREV_AVG $PREV_AUG
pear-bc maze maze 1 diagnostics/precision/bf16/pear-bc-maze-s1 --set bf16=true $PREV_AVG $PREV_AUG
pear-irl maze maze 1 diagnostics/precision/bf16/pear-irl-maze-s1 --set bf16=true $PREV_AVG $PREV_AUG
pear-bc pick pick 3 diagnostics/pick/pear-bc-pick-noavg-s3 $PREV_AVG
pear-irl pick pick 4 diagnostics/pick/pear-irl-pick-noavg-s4 $PREV_AVG
pear-bc pick pick 0 diagnostics/cpu-preset/pear-bc-pick-s0
pear-bc pick pick 1 diagnostics/cpu-preset/pear-bc-pick-s1
pear-bc pick pick 2 diagnostics/cpu-preset/pear-bc-pick-s2
pear-bc pick pick 3 diagnostics/cpu-preset/pear-bc-pick-s3
pear-bc pick pick 4 diagnostics/cpu-preset/pear-bc-pick-s4
pear-irl pick pick 0 diagnostics/cpu-preset/pear-irl-pick-s0
pear-irl pick pick 1 diagnostics/cpu-preset/pear-irl-pick-s1
pear-irl pick pick 2 diagnostics/cpu-preset/pear-irl-pick-s2
pear-irl pick pick 3 diagnostics/cpu-preset/pear-irl-pick-s3
pear-irl pick pick 4 diagnostics/cpu-preset/pear-irl-pick-s4
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-noaug-s0 $PREV_AUG
pear-irl maze maze 0 diagnostics/maze/pear-irl-maze-noaug-s0 $PREV_AUG
pear-bc maze maze 1 diagnostics/maze/pear-bc-maze-noaug-s1 $PREV_AUG
pear-irl maze maze 1 diagnostics/maze/pear-irl-maze-noaug-s1 $PREV_AUG
pear-bc maze maze 2 diagnostics/maze/pear-bc-maze-noaug-s2 $PREV_AUG
pear-irl maze maze 2 diagnostics/maze/pear-irl-maze-noaug-s2 $PREV_AUG
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-psihigh01-s0 --set psi_high=0.1 $PREV_AUG
pear-irl pick pick 3 diagnostics/pick/pear-irl-pick-100k-avg-s3 --steps 100000
pear-bc maze maze 0 diagnostics/cpu-preset/pear-bc-maze-s0
pear-irl maze maze 0 diagnostics/cpu-preset/pear-irl-maze-s0
pear-bc maze maze 1 diagnostics/cpu-preset/pear-bc-maze-s1
pear-irl maze maze 1 diagnostics/cpu-preset/pear-irl-maze-s1
pear-bc maze maze 2 diagnostics/cpu-preset/pear-bc-maze-s2
pear-irl maze maze 2 diagnostics/cpu-preset/pear-irl-maze-s2
pear-bc maze maze_gates 0 diagnostics/cpu-preset/pear-bc-maze-gates-dihedral-s0
pear-irl maze maze_gates 0 diagnostics/cpu-preset/pear-irl-maze-gates-dihedral-s0
pear-bc maze maze_gates 1 diagnostics/cpu-preset/pear-bc-maze-gates-dihedral-s1
pear-irl maze maze_gates 1 diagnostics/cpu-preset/pear-irl-maze-gates-dihedral-s1
pear-bc maze maze_gates 2 diagnostics/cpu-preset/pear-bc-maze-gates-dihedral-s2
pear-irl maze maze_gates 2 diagnostics/cpu-preset/pear-irl-maze-gates-dihedral-s2
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-dihedral-qt5-s0 --set q_thresh=-5
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-dihedral-win5-s0 --set relabel_window=5
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-dihedral-miss1-s0 --set miss_penalty=1.0
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-dihedral-hindsight-s0 --set hindsight_action=true
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-300k-s0 --steps 300000
pear-irl maze maze 0 diagnostics/maze/pear-irl-maze-300k-s0 --steps 300000
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-marginhigh-s0 --set margin_level=high
pear-irl maze maze 0 diagnostics/maze/pear-irl-maze-marginhigh-s0 --set margin_level=high
pear-bc maze maze 1 diagnostics/maze/pear-bc-maze-marginhigh-s1 --set margin_level=high
pear-irl maze maze 1 diagnostics/maze/pear-irl-maze-marginhigh-s1 --set margin_level=high
pear-bc maze maze 0 diagnostics/maze/pear-bc-maze-rel15-s0 --set subgoal_range=0.15
pear-irl maze maze 0 diagnostics/maze/pear-irl-maze-rel15-s0 --set subgoal_range=0.15
pear-bc maze maze_ego 0 diagnostics/cpu-preset/pear-bc-maze-ego-s0
pear-irl maze maze_ego 0 diagnostics/cpu-preset/pear-irl-maze-ego-s0
pear-bc maze maze_ego 1 diagnostics/cpu-preset/pear-bc-maze-ego-s1
pear-irl maze maze_ego 1 diagnostics/cpu-preset/pear-irl-maze-ego-s1
pear-bc maze maze_ego 2 diagnostics/cpu-preset/pear-bc-maze-ego-s2
pear-irl maze maze_ego 2 diagnostics/cpu-preset/pear-irl-maze-ego-s2
pear-bc maze maze_ego 0 diagnostics/maze/pear-bc-maze-ego-upe10-s0 --set updates_per_episode=10
pear-irl maze maze_ego 0 diagnostics/maze/pear-irl-maze-ego-upe10-s0 --set updates_per_episode=10
pear-bc maze maze_ego 0 diagnostics/machines/slow-xeon/pear-bc-maze-ego-2threads-s0 --set threads=2
pear-irl maze maze_ego 0 diagnostics/machines/slow-xeon/pear-irl-maze-ego-2threads-s0 --set threads=2
pear-irl pick pick 0 diagnostics/machines/slow-xeon/pear-irl-pick-s0
pear-bc pick pick 0 diagnostics/machines/slow-xeon/pear-bc-pick-s0
pear-irl pick pick 3 diagnostics/machines/slow-xeon/pear-irl-pick-s3
pear-irl pick pick 4 diagnostics/machines/slow-xeon/pear-irl-pick-s4
pear-irl maze maze_ego 0 diagnostics/machines/epyc/pear-irl-maze-ego-s0 --set threads=2
pear-irl pick pick 0 diagnostics/machines/epyc/pear-irl-pick-s0 --set threads=2
pear-bc pick pick 0 diagnostics/machines/epyc/pear-bc-pick-s0 --set threads=2
pear-bc maze maze_ego 0 diagnostics/machines/epyc/pear-bc-maze-ego-s0 --set threads=2
pear-irl maze maze_ego 0 diagnostics/machines/epyc/pear-irl-maze-ego-inproc-s0 --set threads=2 --set eval_async=false
pear-irl pick pick 0 diagnostics/machines/epyc/pear-irl-pick-inproc-s0 --set threads=2 --set eval_async=false
pear-irl maze maze_ego 0 diagnostics/machines/epyc/pear-irl-maze-ego-nice-s0 --set threads=2
pear-irl pick pick 0 diagnostics/machines/epyc/pear-irl-pick-nice-s0 --set threads=2
pear-irl pick pick 1 diagnostics/machines/epyc/pear-irl-pick-s1
pear-irl pick pick 2 diagnostics/machines/epyc/pear-irl-pick-s2
RUNS
# shellcheck disable=SC2046  # one argument per run folder
$PEAR report results/diagnostics/cpu-preset results/diagnostics/pick results/diagnostics/maze --out results/reports/diagnostics \
    --overwrite
$PEAR report results/diagnostics/cpu-preset/pear-{bc,irl}-pick-s* results/diagnostics/cpu-preset/pear-{bc,irl}-maze-s? \
    results/diagnostics/cpu-preset/pear-{bc,irl}-maze-ego-s? --out results/reports/diagnostics/preset --overwrite
$PEAR report results/diagnostics/machines/epyc/pear-bc-pick-s0 results/diagnostics/machines/epyc/pear-irl-pick-nice-s0 results/diagnostics/machines/epyc/pear-bc-maze-ego-s0 results/diagnostics/machines/epyc/pear-irl-maze-ego-nice-s0 --out results/reports/diagnostics/epyc --overwrite
