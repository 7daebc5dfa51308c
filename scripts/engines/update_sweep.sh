#!/usr/bin/env bash
# Whole training iterations of `faststair train pretrain --engine mujoco` against the update's
# settings (epochs, minibatches, fp32 or bf16 arithmetic) and torch's intra-op threads, one run
# on an idle machine (docs/engines.md, "The update").
#
#   scripts/engines/update_sweep.sh [ENVS]
#
# Each arm trains 4 iterations of stage 1 at the recipe's own policy noise into a temporary run
# directory; its figures are the medians of iterations 2-4 from its progress.csv: env-steps/s
# of the whole iteration, the rollout's and the update's wall time (collect_s, learn_s) and the
# update's share. ENVS defaults to 256. Speed only: whether fewer epochs or minibatches learn as
# well is the walking protocol's question, at equal env steps.
set -euo pipefail
cd "$(dirname "$0")/../.."
n=${1:-256}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
arm() {  # arm NAME INTRA_OP_THREADS [TRAIN OPTIONS ...]
  local name=$1 omp=$2 dir
  shift 2
  dir=$(mktemp -d -p "$tmp")
  OMP_NUM_THREADS=$omp faststair train pretrain --engine mujoco --device cpu --num-envs "$n" \
    --iterations 4 --save-interval 100 --run-dir "$dir" "$@" >"$dir/log" 2>&1
  python - "$name" "$dir/pretrain/progress.csv" <<'EOF'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[2])))[1:]
med = lambda k: statistics.median(float(r[k]) for r in rows)
c, u = med("collect_s"), med("learn_s")
print(f"{sys.argv[1]:<22} {med('env_steps_per_s'):>7.0f} env-steps/s  rollout {c:5.2f} s  "
      f"update {u:5.2f} s ({100 * u / (c + u):.0f} %)")
EOF
}
echo "N=$n, 2 engine threads"
arm "default (5 x 4), 2 op" 2
arm "intra-op 1" 1
arm "epochs 3" 2 --ppo.epochs 3
arm "minibatches 2" 2 --ppo.mini-batches 2
arm "bf16, 2 op" 2 --update-precision bf16
arm "bf16, intra-op 1" 1 --update-precision bf16
arm "default again" 2
