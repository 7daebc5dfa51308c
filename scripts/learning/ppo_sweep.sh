#!/usr/bin/env bash
# The stage-1 settings sweep of docs/learning.md: short chunks from the committed checkpoint,
# one option changed each, run one after another (each needs every core).
#   scripts/learning/ppo_sweep.sh OUT MINUTES
# Each arm's return and work directory go to OUT/<arm> and OUT/<arm>_work; compare them with
#   python scripts/learning/compare_arms.py OUT control gait05 kl02 ...
set -euo pipefail
out=${1:?usage: ppo_sweep.sh OUT MINUTES}
minutes=${2:?usage: ppo_sweep.sh OUT MINUTES}
arm() {
  local name=$1
  shift
  rm -rf "$out/$name" "$out/${name}_work"
  OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 faststair chunk run pretrain --engine mujoco --device cpu \
    --num-envs 512 --init-std 0.3 --output-init-gain 0.01 --disturbance-scale 0 \
    --minutes "$minutes" --checkpoints checkpoints/g1 --out "$out/$name" \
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
