"""`faststair bench env` times both tasks (and, on the MuJoCo C engine, the stair task on both
engines) and ends on the ratio lines."""

import json
import re


def test_bench_env_prints_the_ratios_last(tmp_path, capsys):
  from faststair.bench.env import BenchEnvArgs

  out = tmp_path / "env.json"
  result = BenchEnvArgs(num_envs=2, steps=4, warmup=2, device="cpu", out=out).run()
  *_, task_line, engine_line = capsys.readouterr().out.strip().splitlines()
  m = re.fullmatch(
    r"ratio FastStair/Mjlab-Velocity-Rough-Unitree-G1 env-steps/s at N=2: ([0-9.]+)", task_line
  )
  assert m and float(m.group(1)) == round(result.ratio, 3)
  m = re.fullmatch(
    r"ratio FastStair on mujoco \(\d threads\) / on mjlab, env-steps/s at N=2: ([0-9.]+)",
    engine_line,
  )
  assert m and float(m.group(1)) == round(result.engine_ratio, 2)
  saved = json.loads(out.read_text())
  ours, cpu = "FastStair-Pretrain-G1", "FastStair-Pretrain-G1 (mujoco)"
  assert set(saved["tasks"]) == {"Mjlab-Velocity-Rough-Unitree-G1", ours, cpu}
  assert saved["engine"] == "mujoco"  # --engine auto on a CPU
  assert saved["tasks"][ours]["engine"] == "mjlab" and saved["tasks"][cpu]["engine"] == "mujoco"
  rates = {k: v["env_steps_per_s"] for k, v in saved["tasks"].items()}
  assert abs(saved["engine_ratio"] - rates[cpu] / rates[ours]) < 1e-9
  phases = saved["tasks"][cpu]["phase_ms_per_step"]
  assert set(phases) == {"physics", "sync", "rays", "managers"}
  assert phases["physics"] > 0 and phases["rays"] > 0 and phases["sync"] > 0
  assert phases["managers"] > 0  # the rest of the step: what the engine does not time
  assert saved["tasks"][ours]["planner_ms_per_step"] > 0
  # Each env's resident memory: positive (its MjData, MuJoCo Warp's arrays, the sensors), and
  # printed with its task.
  assert all(t["memory_gib"] > 0 for t in saved["tasks"].values())
  assert result.tasks[cpu].memory_gib == saved["tasks"][cpu]["memory_gib"]
