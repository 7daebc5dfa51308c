#!/usr/bin/env bash
# Whole training iterations of `faststair train pretrain --engine mujoco`, this checkout against
# an earlier commit, A B A B in one run on an idle machine (docs/engines.md).
#
#   scripts/engines/iteration_ab.sh [OLD_COMMIT] [ENVS ...]
#
# OLD_COMMIT (default 40038d1: the thread-pool engine and mjlab's 7-capsule soles) is checked
# out into a temporary worktree and run from the same venv with PYTHONPATH pointing at its
# sources (the editable install's path entry comes after PYTHONPATH). Each run trains 4
# iterations of stage 1 at the recipe's own policy noise (init std 1, disturbances on) into a
# temporary run directory; the figure is the median env-steps/s of iterations 2-4 from its
# progress.csv (the first builds the update's graph). ENVS defaults to 256 and 1024.
set -euo pipefail
cd "$(dirname "$0")/../.."
old=${1:-40038d1}
shift || true
envs=("${@:-256 1024}")
read -r -a envs <<<"${envs[*]}"
tmp=$(mktemp -d)
trap 'git worktree remove --force "$tmp/old" >/dev/null 2>&1 || true; rm -rf "$tmp"' EXIT
git worktree add -q --detach "$tmp/old" "$old"
run() {  # run CODE_DIR ENVS -> median env-steps/s of iterations 2..4
  local src=$1 n=$2 dir
  dir=$(mktemp -d -p "$tmp")
  PYTHONPATH="$src" python -c 'import sys; from faststair.cli import main; sys.argv[0] = "faststair"; main()' \
    train pretrain --engine mujoco --device cpu --num-envs "$n" --iterations 4 \
    --save-interval 100 --run-dir "$dir" >"$dir/log" 2>&1
  python - "$dir/pretrain/progress.csv" <<'EOF'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print(f"{statistics.median(float(r['env_steps_per_s']) for r in rows[1:]):.0f}")
EOF
}
for n in "${envs[@]}"; do
  for pass in 1 2; do
    new=$(run "$PWD/src" "$n")
    was=$(run "$tmp/old/src" "$n")
    echo "envs $n pass $pass: now $new, $old $was env-steps/s, ratio $(python -c "print(f'{$new / $was:.2f}')")"
  done
done
