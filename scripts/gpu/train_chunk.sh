#!/usr/bin/env bash
# One budgeted chunk of FastStair training on a GPU host, as one time-limited job (docs/gpu.md):
#   OUT=... scripts/gpu/train_chunk.sh STAGE MINUTES [CHUNK-RUN OPTIONS...]
# trains STAGE at 4096 envs for MINUTES of wall time in all (benchmark and start-up
# included), resuming from checkpoints/$ROBOT/STAGE/ if it holds a checkpoint, and writes to
# $OUT: the compact checkpoint, contract.json, progress.csv (per-iteration scalars), chunk.json
# (env-steps/s, planner ms/step CUDA-synchronised, peak GPU memory, FastStair/mjlab throughput),
# bench_env.json and train.log. Back here: `faststair chunk commit DIR`. Options after MINUTES
# go to `faststair chunk run` as they are (e.g. --disturbance-scale 0.5 --update-precision bf16).
# Environment: ROBOT (g1), CHECKPOINTS (checkpoints/$ROBOT), NUM_ENVS (4096), DEVICE (cuda),
# BENCH_STEPS (100; 0: no benchmark), ITERATIONS (the paper preset's), WORK_DIR (/tmp/faststair_chunk), SITE (/tmp/site: the wheels
# install_wheels.sh installed), PYTHON (python3). The CPU dry run in tests/rl/test_chunk.py
# sets them small.
set -euo pipefail
stage=${1:?usage: train_chunk.sh STAGE MINUTES}
minutes=${2:?usage: train_chunk.sh STAGE MINUTES}
: "${OUT:?set OUT to the folder the return goes to (the output folder of the job)}"
cd "$(dirname "$0")/../.."
ROBOT=${ROBOT:-g1}
SITE=${SITE:-/tmp/site}
PYTHON=${PYTHON:-python3}
if [ -d "$SITE/mjlab" ]; then
  export PYTHONPATH="$SITE:src:${PYTHONPATH:-}"
else
  export PYTHONPATH="src:${PYTHONPATH:-}"
fi
export PYTHONUNBUFFERED=1
mkdir -p "$OUT"
if command -v nvidia-smi >/dev/null; then nvidia-smi --query-gpu=name,memory.total --format=csv,noheader || true; fi
started=$(date +%s)
iterations=()
[ -n "${ITERATIONS:-}" ] && iterations=(--iterations "$ITERATIONS")
bench=()
if [ "${BENCH_STEPS:-100}" -gt 0 ]; then
  # Its own process: its envs' GPU memory is gone before training starts, and Warp's kernel
  # cache it fills on disk serves the training's env build.
  "$PYTHON" -m faststair.cli bench env --num-envs "${NUM_ENVS:-4096}" \
    --device "${DEVICE:-cuda}" --robot "$ROBOT" --steps "${BENCH_STEPS:-100}" \
    --out "$OUT/bench_env.json" 2>&1 | tee "$OUT/train.log"
  bench=(--bench "$OUT/bench_env.json")
fi
left=$(awk -v m="$minutes" -v s="$started" -v n="$(date +%s)" 'BEGIN { printf "%.3f", m - (n - s) / 60 }')
"$PYTHON" -m faststair.cli chunk run "$stage" --minutes "$left" \
  --checkpoints "${CHECKPOINTS:-checkpoints/$ROBOT}" --robot "$ROBOT" --out "$OUT" \
  --num-envs "${NUM_ENVS:-4096}" --device "${DEVICE:-cuda}" "${bench[@]}" \
  --work-dir "${WORK_DIR:-/tmp/faststair_chunk}" "${iterations[@]}" "${@:3}" 2>&1 \
  | tee -a "$OUT/train.log"
