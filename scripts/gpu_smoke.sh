#!/usr/bin/env bash
# GPU checks, for a session whose task is lent the device machine (one short, prepared run):
#   1. the planner benchmark on CUDA (pure torch: runs with the device image's PyTorch);
#   2. if mjlab is importable there, the env benchmark and a short stage-1 run at 4096 envs.
# The device image has no mjlab; warp-lang's wheel (149 MB) is larger than the 64 MiB a device
# call may carry, so step 2 only runs where mjlab is installed. Carried wheels (osqp for the
# serial baseline) go in .whl/ (see the device tool's README); results land in $OUT.
set -euo pipefail
OUT=${OUT:-/tmp/faststair_gpu}
mkdir -p "$OUT"
if compgen -G ".whl/*.whl" >/dev/null; then
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site .whl/*.whl
  export PYTHONPATH=/tmp/site:${PYTHONPATH:-}
fi
export PYTHONPATH=src:${PYTHONPATH:-} PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,memory.total --format=csv || true
python3 - "$OUT" <<'PY'
import sys
from pathlib import Path

from faststair.bench.planner import BenchPlannerArgs

BenchPlannerArgs(device="cuda", out=Path(sys.argv[1]) / "bench_planner_cuda.json").run()
PY
if python3 -c "import mjlab" 2>/dev/null; then
  python3 -m faststair.cli bench env --num-envs 4096 --device cuda --steps 200 --out "$OUT/bench_env_cuda.json"
  python3 -m faststair.cli train pretrain --num-envs 4096 --iterations 60 --device cuda \
    --run-dir "$OUT/run" --save-interval 20 | tee "$OUT/train.log" | grep "^\[faststair\]"
else
  echo "mjlab is not importable on this machine: env benchmark and training skipped"
fi
