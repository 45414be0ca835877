#!/usr/bin/env bash
# The issue-5 learning runs (results/README.md): cpu preset, one torch thread each. PEAR-BC and PEAR-IRL,
# seed 0, on pick and on the default maze (random goals); seed 1 on that maze; maze with the authors' fixed
# start and goal corners (goal_mode=fixed, the setting of the reference curves in SPEC §6); maze with the
# gates observation (obs_mode=gates); and two pick diagnostics that give only one level the GAIL term
# (il_high); maze with mirrored training rows (augment=reflect), also with the gates observation; seed 1 on
# pick; diagnostics (diag-*: demos cut after success, a stronger RL term, fresh training layouts, more
# updates); pick PEAR-IRL with the previous pick settings (diag-pick-irl-prev-*, and the older diag-pick-irl
# rows with the same four --set values), the GAIL fixes one by one and an RL-weight sweep. Every run before
# the cpu preset's averaged evaluation actor carries $PREV_AVG (the previous preset's seeds: diag-*-noavg-*);
# then the preset with the averaged actor (pick seeds 0-4, maze seeds 0-2) and two diagnostics with it (a ten
# times larger high-level psi on the maze, pick PEAR-IRL at 100k); every maze run before the preset's eight-fold
# layout augmentation (augment=dihedral) carries $PREV_AUG (its seeds: diag-maze-*-noaug-*); the last block is
# the maze preset as it stands (seeds 0-2), the same with the gates observation, and diagnostics (a
# higher threshold, a 5-step window, a miss penalty, hindsight actions, 300k steps, the margin on the high level,
# relative subgoals), then the maze with the wall grid seen from the gripper (obs_mode=ego, seeds 0-2, and with half the
# updates per episode); last, slow/: preset seeds run again on the slower machine of 2026-12-17/18 (the ego maze seed 0
# alone with both cores, threads=2; pick seed 0 and PEAR-IRL seeds 3 and 4, where bf16=auto resolves to fp32 there), left
# out of the report as duplicate seeds; epyc/: the four seed-0 runs again on the machine of 2026-12-18, one at a time,
# alone with both cores, evaluations in a child (eval_async; at normal priority then, commit e54ceb8), two of them with
# in-process evaluation (*-inproc-*) and again with the child at nice 19 (*-nice-*, the current code): the timing
# triples; then pick PEAR-IRL seeds 1 and 2 there (fp32, two at a time); left out of the report too. The cpu preset
# runs pick in bf16 (where the CPU has it) and maze in fp32; fp32/ and bf16/ hold the other precision of the same runs (the bf16
# comparison), which the report leaves out. Demos are collected first when missing; training reads the env options from
# the demo file. Each run's metrics.jsonl, config.json and env.json are copied to results/<run>/, and
# `pear report` draws them.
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
# algo env demo-file seed run-name [extra pear-train arguments]
while read -r algo env demo seed name extra; do
  [ -n "$algo" ] || continue
  out="runs/$name"
  if [ -f "$out/checkpoint.pt" ]; then resume=--resume; else resume=; fi
  # shellcheck disable=SC2086  # $extra holds several words
  /usr/bin/time -f "$name: %e s" $PEAR train --algo "$algo" --env "$env" --seed "$seed" --preset cpu \
      --demos "data/${demo}_demos.h5" --out "$out" $resume $extra < /dev/null
  mkdir -p "results/$name"
  cp "$out/metrics.jsonl" "$out/config.json" "$out/env.json" "results/$name/"
done <<RUNS
pear-bc pick pick 0 diag-pick-bc-noavg-s0 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-prev-s0 $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-bc maze maze 0 diag-maze-bc-noavg-s0 $PREV_AVG $PREV_AUG
pear-irl maze maze 0 diag-maze-irl-noavg-s0 $PREV_AVG $PREV_AUG
pear-bc maze maze 1 diag-maze-bc-noavg-s1 $PREV_AVG $PREV_AUG
pear-irl maze maze 1 diag-maze-irl-noavg-s1 $PREV_AVG $PREV_AUG
pear-bc maze maze 2 diag-maze-bc-noavg-s2 $PREV_AVG $PREV_AUG
pear-irl maze maze 2 diag-maze-irl-noavg-s2 $PREV_AVG $PREV_AUG
pear-bc maze maze_fixed 0 pear-bc-maze-fixed-s0 $PREV_AVG $PREV_AUG
pear-irl maze maze_fixed 0 pear-irl-maze-fixed-s0 $PREV_AVG $PREV_AUG
pear-bc maze maze_gates 0 pear-bc-maze-gates-s0 $PREV_AVG $PREV_AUG
pear-irl maze maze_gates 0 pear-irl-maze-gates-s0 $PREV_AVG $PREV_AUG
pear-bc maze maze_gates 1 pear-bc-maze-gates-s1 $PREV_AVG $PREV_AUG
pear-irl maze maze_gates 1 pear-irl-maze-gates-s1 $PREV_AVG $PREV_AUG
pear-bc maze maze 0 pear-bc-maze-reflect-s0 --set augment=reflect $PREV_AVG
pear-irl maze maze 0 pear-irl-maze-reflect-s0 --set augment=reflect $PREV_AVG
pear-bc maze maze 1 pear-bc-maze-reflect-s1 --set augment=reflect $PREV_AVG
pear-irl maze maze 1 pear-irl-maze-reflect-s1 --set augment=reflect $PREV_AVG
pear-bc maze maze 2 pear-bc-maze-reflect-s2 --set augment=reflect $PREV_AVG
pear-irl maze maze 2 pear-irl-maze-reflect-s2 --set augment=reflect $PREV_AVG
pear-bc maze maze_gates 0 pear-bc-maze-gates-reflect-s0 --set augment=reflect $PREV_AVG
pear-irl maze maze_gates 0 pear-irl-maze-gates-reflect-s0 --set augment=reflect $PREV_AVG
pear-bc maze maze_gates 1 pear-bc-maze-gates-reflect-s1 --set augment=reflect $PREV_AVG
pear-irl maze maze_gates 1 pear-irl-maze-gates-reflect-s1 --set augment=reflect $PREV_AVG
pear-bc maze maze_gates 2 pear-bc-maze-gates-reflect-s2 --set augment=reflect $PREV_AVG
pear-irl maze maze_gates 2 pear-irl-maze-gates-reflect-s2 --set augment=reflect $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-low --steps 20000 --set il_high=bc $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-bc pick pick 0 diag-pick-irl-high --steps 20000 --set il_high=irl $PREV_AVG
pear-bc pick pick 1 diag-pick-bc-noavg-s1 $PREV_AVG
pear-irl pick pick 1 diag-pick-irl-prev-s1 $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-tail7 --steps 20000 --set demo_tail=7 $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-low-tail7 --steps 20000 --set demo_tail=7 --set il_high=bc $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-low-rl01 --steps 20000 --set il_high=bc $PREV_GAIL --set rl_scale=0.1 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-tail7-gp10 --steps 20000 --set demo_tail=7 --set disc_gp=10 $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-low-tail7-gp10 --steps 20000 --set demo_tail=7 --set disc_gp=10 --set il_high=bc $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-irl maze maze 0 diag-maze-irl-fresh --set train_configs=fresh $PREV_AVG $PREV_AUG
pear-bc maze maze 0 diag-maze-bc-fresh --set train_configs=fresh $PREV_AVG $PREV_AUG
pear-irl maze maze 0 diag-maze-irl-reflect-utd40 --set augment=reflect --set updates_per_episode=40 $PREV_AVG
pear-bc maze maze 0 diag-maze-pear-bc-reflect-h3x256 --set augment=reflect --set hidden=256,256,256 $PREV_AVG
pear-irl maze maze 0 diag-maze-pear-irl-reflect-h3x256 --set augment=reflect --set hidden=256,256,256 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-noavg-s0 $PREV_AVG
pear-irl pick pick 1 diag-pick-irl-noavg-s1 $PREV_AVG
pear-irl pick pick 2 diag-pick-irl-noavg-s2 $PREV_AVG
pear-irl pick pick 3 diag-pick-irl-noavg-s3 $PREV_AVG
pear-bc pick pick 2 diag-pick-bc-noavg-s2 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-beta05 --steps 20000 --set norm_inputs=all --set expert_fraction=0.125 --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-beta05-ef05 --steps 20000 --set norm_inputs=all --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-beta05-normdemos --steps 20000 --set expert_fraction=0.125 --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-beta05-ef05-normdemos --steps 20000 --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-rl0001 --set rl_scale=0.001 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-rl0001-tail7 --set rl_scale=0.001 --set demo_tail=7 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-rl001 --set rl_scale=0.01 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-rl005 --set rl_scale=0.05 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-rl01 --set rl_scale=0.1 $PREV_AVG
pear-irl pick pick 1 diag-pick-irl-rl005-s1 --set rl_scale=0.05 $PREV_AVG
pear-irl pick pick 1 diag-pick-irl-rl01-s1 --set rl_scale=0.1 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-s0-100k --steps 100000 $PREV_AVG
pear-irl pick pick 1 diag-pick-irl-s1-100k --steps 100000 $PREV_AVG
pear-irl pick pick 2 diag-pick-irl-s2-100k --steps 100000 $PREV_AVG
pear-irl pick pick 0 diag-pick-irl-rl03-prevgail $PREV_GAIL $PREV_AVG
pear-bc pick pick 0 diag-pick-bc-irl-settings --set norm_inputs=demos --set gan_beta1=0.5 --set expert_fraction=0.5 --set rl_scale=0.3 $PREV_AVG
pear-irl maze maze 0 diag-maze-irl-gailfix --set gan_beta1=0.5 --set expert_fraction=0.5 $PREV_AVG $PREV_AUG
pear-irl maze maze 0 diag-maze-irl-gailfix-normdemos --set gan_beta1=0.5 --set expert_fraction=0.5 --set norm_inputs=demos $PREV_AVG $PREV_AUG
pear-bc pick pick 0 fp32/pear-bc-pick-s0 --set bf16=false $PREV_AVG
pear-irl pick pick 0 fp32/pear-irl-pick-s0 --set bf16=false $PREV_GAIL --set rl_scale=0.001 $PREV_AVG
pear-bc maze maze 0 bf16/pear-bc-maze-s0 --set bf16=true $PREV_AVG $PREV_AUG
pear-irl maze maze 0 bf16/pear-irl-maze-s0 --set bf16=true $PREV_AVG $PREV_AUG
pear-bc maze maze 1 bf16/pear-bc-maze-s1 --set bf16=true $PREV_AVG $PREV_AUG
pear-irl maze maze 1 bf16/pear-irl-maze-s1 --set bf16=true $PREV_AVG $PREV_AUG
pear-bc pick pick 3 diag-pick-bc-noavg-s3 $PREV_AVG
pear-irl pick pick 4 diag-pick-irl-noavg-s4 $PREV_AVG
pear-bc pick pick 0 pear-bc-pick-s0
pear-bc pick pick 1 pear-bc-pick-s1
pear-bc pick pick 2 pear-bc-pick-s2
pear-bc pick pick 3 pear-bc-pick-s3
pear-bc pick pick 4 pear-bc-pick-s4
pear-irl pick pick 0 pear-irl-pick-s0
pear-irl pick pick 1 pear-irl-pick-s1
pear-irl pick pick 2 pear-irl-pick-s2
pear-irl pick pick 3 pear-irl-pick-s3
pear-irl pick pick 4 pear-irl-pick-s4
pear-bc maze maze 0 diag-maze-bc-noaug-s0 $PREV_AUG
pear-irl maze maze 0 diag-maze-irl-noaug-s0 $PREV_AUG
pear-bc maze maze 1 diag-maze-bc-noaug-s1 $PREV_AUG
pear-irl maze maze 1 diag-maze-irl-noaug-s1 $PREV_AUG
pear-bc maze maze 2 diag-maze-bc-noaug-s2 $PREV_AUG
pear-irl maze maze 2 diag-maze-irl-noaug-s2 $PREV_AUG
pear-bc maze maze 0 diag-maze-bc-psihigh01 --set psi_high=0.1 $PREV_AUG
pear-irl pick pick 3 diag-pick-irl-s3-100k-avg --steps 100000
pear-bc maze maze 0 pear-bc-maze-s0
pear-irl maze maze 0 pear-irl-maze-s0
pear-bc maze maze 1 pear-bc-maze-s1
pear-irl maze maze 1 pear-irl-maze-s1
pear-bc maze maze 2 pear-bc-maze-s2
pear-irl maze maze 2 pear-irl-maze-s2
pear-bc maze maze_gates 0 pear-bc-maze-gates-dihedral-s0
pear-irl maze maze_gates 0 pear-irl-maze-gates-dihedral-s0
pear-bc maze maze_gates 1 pear-bc-maze-gates-dihedral-s1
pear-irl maze maze_gates 1 pear-irl-maze-gates-dihedral-s1
pear-bc maze maze_gates 2 pear-bc-maze-gates-dihedral-s2
pear-irl maze maze_gates 2 pear-irl-maze-gates-dihedral-s2
pear-bc maze maze 0 diag-maze-bc-dihedral-qt5-s0 --set q_thresh=-5
pear-bc maze maze 0 diag-maze-bc-dihedral-win5-s0 --set relabel_window=5
pear-bc maze maze 0 diag-maze-bc-dihedral-miss1-s0 --set miss_penalty=1.0
pear-bc maze maze 0 diag-maze-bc-dihedral-hindsight-s0 --set hindsight_action=true
pear-bc maze maze 0 diag-maze-bc-300k-s0 --steps 300000
pear-irl maze maze 0 diag-maze-irl-300k-s0 --steps 300000
pear-bc maze maze 0 diag-maze-bc-marginhigh-s0 --set margin_level=high
pear-irl maze maze 0 diag-maze-irl-marginhigh-s0 --set margin_level=high
pear-bc maze maze 1 diag-maze-bc-marginhigh-s1 --set margin_level=high
pear-irl maze maze 1 diag-maze-irl-marginhigh-s1 --set margin_level=high
pear-bc maze maze 0 diag-maze-bc-rel15-s0 --set subgoal_range=0.15
pear-irl maze maze 0 diag-maze-irl-rel15-s0 --set subgoal_range=0.15
pear-bc maze maze_ego 0 pear-bc-maze-ego-s0
pear-irl maze maze_ego 0 pear-irl-maze-ego-s0
pear-bc maze maze_ego 1 pear-bc-maze-ego-s1
pear-irl maze maze_ego 1 pear-irl-maze-ego-s1
pear-bc maze maze_ego 2 pear-bc-maze-ego-s2
pear-irl maze maze_ego 2 pear-irl-maze-ego-s2
pear-bc maze maze_ego 0 diag-maze-bc-ego-upe10-s0 --set updates_per_episode=10
pear-irl maze maze_ego 0 diag-maze-irl-ego-upe10-s0 --set updates_per_episode=10
pear-bc maze maze_ego 0 slow/pear-bc-maze-ego-2threads-s0 --set threads=2
pear-irl maze maze_ego 0 slow/pear-irl-maze-ego-2threads-s0 --set threads=2
pear-irl pick pick 0 slow/pear-irl-pick-s0
pear-bc pick pick 0 slow/pear-bc-pick-s0
pear-irl pick pick 3 slow/pear-irl-pick-s3
pear-irl pick pick 4 slow/pear-irl-pick-s4
pear-irl maze maze_ego 0 epyc/pear-irl-maze-ego-s0 --set threads=2
pear-irl pick pick 0 epyc/pear-irl-pick-s0 --set threads=2
pear-bc pick pick 0 epyc/pear-bc-pick-s0 --set threads=2
pear-bc maze maze_ego 0 epyc/pear-bc-maze-ego-s0 --set threads=2
pear-irl maze maze_ego 0 epyc/pear-irl-maze-ego-inproc-s0 --set threads=2 --set eval_async=false
pear-irl pick pick 0 epyc/pear-irl-pick-inproc-s0 --set threads=2 --set eval_async=false
pear-irl maze maze_ego 0 epyc/pear-irl-maze-ego-nice-s0 --set threads=2
pear-irl pick pick 0 epyc/pear-irl-pick-nice-s0 --set threads=2
pear-irl pick pick 1 epyc/pear-irl-pick-s1
pear-irl pick pick 2 epyc/pear-irl-pick-s2
RUNS
# shellcheck disable=SC2046  # one argument per run folder
$PEAR report $(find results -mindepth 1 -maxdepth 1 -type d ! -name fp32 ! -name bf16 ! -name slow ! -name epyc ! -name report | sort) --out results/report
$PEAR report results/pear-{bc,irl}-pick-s* results/pear-{bc,irl}-maze-s? results/pear-{bc,irl}-maze-ego-s? --out results/report/preset
$PEAR report results/epyc/pear-bc-pick-s0 results/epyc/pear-irl-pick-nice-s0 results/epyc/pear-bc-maze-ego-s0 results/epyc/pear-irl-maze-ego-nice-s0 --out results/report/epyc
