"""`faststair bench env` times both tasks (and, on the MuJoCo C engine, the stair task on both
engines, per env step and over whole PPO iterations) and ends on the ratio lines."""

import json
import re

import pytest


def test_bench_env_prints_the_ratios_last(tmp_path, capsys):
  from faststair.bench.env import BenchEnvArgs
  from faststair.rl.bench_result import BenchEnvResult

  out = tmp_path / "env.json"
  args = BenchEnvArgs(num_envs=2, steps=4, warmup=2, ppo_iterations=2, device="cpu", out=out)
  result = args.run()
  *_, task_line, engine_line, ppo_line = capsys.readouterr().out.strip().splitlines()
  m = re.fullmatch(
    r"ratio FastStair/Mjlab-Velocity-Rough-Unitree-G1 env-steps/s at N=2: ([0-9.]+)", task_line
  )
  assert m and float(m.group(1)) == round(result.ratio, 3)
  m = re.fullmatch(
    r"ratio FastStair on mujoco \(\d threads\) / on mjlab, env-steps/s at N=2: ([0-9.]+)",
    engine_line,
  )
  assert m and float(m.group(1)) == round(result.engine_ratio, 2)
  m = re.fullmatch(
    r"ratio FastStair on mujoco \(\d threads\) / on mjlab, env-steps/s over whole PPO "
    r"iterations at N=2: ([0-9.]+)",
    ppo_line,
  )
  assert m and float(m.group(1)) == round(result.ppo_engine_ratio, 2)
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
  # The bare physics of the task's model: the engine's limit, above the whole env step (which
  # adds the managers, the sync and the rays to the same physics); the mjlab tasks have none.
  limit = saved["tasks"][cpu]["physics_limit_env_steps_per_s"]
  assert limit > rates[cpu]
  assert "physics_limit_env_steps_per_s" not in saved["tasks"][ours]
  # Each env's resident memory: positive (its MjData, MuJoCo Warp's arrays, the sensors), and
  # printed with its task.
  assert all(t["memory_gib"] > 0 for t in saved["tasks"].values())
  assert result.tasks[cpu].memory_gib == saved["tasks"][cpu]["memory_gib"]
  # Whole PPO iterations: timed for the stair task on both engines, not for mjlab's task.
  ppo = {k: v.get("ppo_samples_per_s") for k, v in saved["tasks"].items()}
  assert ppo["Mjlab-Velocity-Rough-Unitree-G1"] is None and ppo[ours] > 0 and ppo[cpu] > 0
  assert abs(saved["ppo_engine_ratio"] - ppo[cpu] / ppo[ours]) < 1e-9
  # Where a whole iteration's time goes: the runner's phases on both engines, the env phase
  # split by the MuJoCo C engine's clocks, the phases summing to the iteration's wall time.
  split = saved["tasks"][cpu]["ppo_iteration_ms"]
  top = {"act", "env", "storage", "returns", "update", "checkpoint", "other"}
  assert set(split) == top | {"env.sync", "env.physics", "env.rays", "env.managers"}
  assert split["env"] == pytest.approx(sum(v for k, v in split.items() if k.startswith("env.")))
  assert split["env.physics"] > 0 and split["update"] > 0 and split["other"] >= 0
  assert split["checkpoint"] > 0  # iteration 0's save, timed apart from the rest
  # The rollout's and the update's phases are what progress.csv's rate is made of (2 iterations:
  # the second alone is timed).
  runner_s = 1e-3 * sum(split[k] for k in ("act", "env", "storage", "returns", "update"))
  assert 2 * 24 / runner_s == pytest.approx(ppo[cpu], rel=1e-6)
  assert set(saved["tasks"][ours]["ppo_iteration_ms"]) == top
  assert BenchEnvResult.read(out) == result  # the file holds every field
  assert saved["actions"] == "policy"  # the recipe's fresh policy's draws, the default


def test_bench_env_times_envpool_beside_the_engine(tmp_path):
  """The peer anchor, where the ``peers`` extra is installed: EnvPool's Playground G1 at the
  same N, and the engine's ratio to it."""
  pytest.importorskip("envpool")
  from faststair.bench.env import BenchEnvArgs

  result = BenchEnvArgs(num_envs=4, steps=4, warmup=2, device="cpu", engine="mujoco").run()
  assert result.envpool is not None and result.envpool.env_steps_per_s > 0
  cpu = result.tasks["FastStair-Pretrain-G1 (mujoco)"].env_steps_per_s
  assert result.envpool_ratio == pytest.approx(cpu / result.envpool.env_steps_per_s)


@pytest.mark.parametrize("iterations", [1, -2])
def test_bench_env_refuses_ppo_iterations_it_cannot_time(iterations):
  from faststair.bench.env import BenchEnvArgs
  from faststair.utils.errors import FastStairInputError

  with pytest.raises(FastStairInputError, match=f"--ppo-iterations .* got {iterations}"):
    BenchEnvArgs(num_envs=2, steps=4, ppo_iterations=iterations, device="cpu").run()
