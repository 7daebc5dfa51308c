#!/usr/bin/env bash
# The stage-1 settings sweep of docs/learning.md: short chunks from the standing run's
# model_1138, one option changed each, run one after another (each needs every core).
#   scripts/learning/ppo_sweep.sh CHECKPOINTS OUT MINUTES
# CHECKPOINTS holds that run's pretrain/ as commit 8b1c179 left it (checkpoints/g1 now holds the
# walking lineage), e.g.
#   mkdir -p sweep/pretrain && for f in model_1138.pt progress.csv chunks.json contract.json; do
#     git show "8b1c179:checkpoints/g1/pretrain/$f" > "sweep/pretrain/$f"; done
# Every arm runs the recipe of then, given explicitly (today's defaults are the walk levers and
# the 1e-4 learning-rate floor): every walk lever off and rsl_rl's 1e-5 floor.
# Each arm's return and work directory go to OUT/<arm> and OUT/<arm>_work; compare them with
#   python scripts/learning/compare_arms.py OUT control gait05 kl02 ...
set -euo pipefail
checkpoints=${1:?usage: ppo_sweep.sh CHECKPOINTS OUT MINUTES}
out=${2:?usage: ppo_sweep.sh CHECKPOINTS OUT MINUTES}
minutes=${3:?usage: ppo_sweep.sh CHECKPOINTS OUT MINUTES}
then_recipe=(
  --walk.feet-phase-weight 0 --walk.penalty-curriculum None --walk.no-rough-with-level
  --walk.phase-travel-std None --walk.no-yaw-rate-tracking --ppo.learning-rate-min 1e-5
)
arm() {
  local name=$1
  shift
  rm -rf "$out/$name" "$out/${name}_work"
  OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 faststair chunk run pretrain --engine mujoco --device cpu \
    --num-envs 512 --init-std 0.3 --output-init-gain 0.01 --disturbance-scale 0 \
    "${then_recipe[@]}" --minutes "$minutes" --checkpoints "$checkpoints" --out "$out/$name" \
    --work-dir "$out/${name}_work" "$@" > "$out/$name.log" 2>&1
}
mkdir -p "$out"
arm control
arm gait05 --gait-contact-weight 0.5
arm kl02 --ppo.desired-kl 0.02
arm mb2 --ppo.mini-batches 2
arm ep3 --ppo.epochs 3
arm roll48 --ppo.rollout-steps 48
arm fixed3e4 --ppo.schedule fixed --ppo.learning-rate 3e-4
arm control2 --seed 43
