"""`faststair bench env` times both tasks and ends on the ratio line."""

import json
import re


def test_bench_env_prints_the_ratio_last(tmp_path, capsys):
  from faststair.bench.env import BenchEnvArgs

  out = tmp_path / "env.json"
  result = BenchEnvArgs(num_envs=2, steps=4, warmup=2, device="cpu", out=out).run()
  last = capsys.readouterr().out.strip().splitlines()[-1]
  m = re.fullmatch(
    r"ratio FastStair/Mjlab-Velocity-Rough-Unitree-G1 env-steps/s at N=2: ([0-9.]+)", last
  )
  assert m and float(m.group(1)) == round(result["ratio"], 3)
  saved = json.loads(out.read_text())
  assert set(saved["tasks"]) == {"Mjlab-Velocity-Rough-Unitree-G1", "FastStair-Pretrain-G1"}
  assert saved["tasks"]["FastStair-Pretrain-G1"]["planner_ms_per_step"] > 0
