"""`faststair bench env`: env-steps/s of the stair task beside mjlab's own rough velocity task.

Both tasks are built for the same robot, number of environments and device, and stepped with
the same (zero, i.e. default-pose) actions, so the ratio isolates what FastStair adds per step:
the 37 x 25 elevation-map ray cast, the planner, the swing reference and the extra terms.
The planner's ms/step is timed after the throughput, in steps CUDA-synchronised around the
planner call alone (so the stalls do not bias the throughput). For
a robot other than the G1 the G1's two tasks are timed too and reported beside it.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from faststair.robots.spec import RobotDescription


@dataclass(kw_only=True)
class BenchEnvArgs:
  """Throughput of the FastStair task vs mjlab's rough velocity task (same robot, N, device)."""

  num_envs: int = 64
  """Parallel environments."""
  device: str = "auto"
  """cpu, cuda, cuda:N or auto."""
  robot: str = "g1"
  """Robot: g1 (mjlab's Unitree G1) or oli (LimX Oli, from --robot-description)."""
  robot_description: RobotDescription = None
  beside_g1: bool = True
  """For a robot other than the G1, also time the G1's two tasks and report both."""
  steps: int = 100
  """Timed env steps per task (after warm-up)."""
  warmup: int = 10
  out: Path | None = None
  """Write the results as JSON here."""

  def run(self) -> dict:
    return bench_env(self)


def _throughput(cfg, device: str, steps: int, warmup: int) -> dict:
  import torch

  from faststair.tasks.env import make_env

  env = make_env(cfg, device)
  env.reset()
  actions = torch.zeros(env.num_envs, env.action_manager.total_action_dim, device=device)
  sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
  for _ in range(warmup):
    env.step(actions)
  sync()
  start = time.perf_counter()
  for _ in range(steps):
    env.step(actions)
  sync()
  elapsed = time.perf_counter() - start
  out = {"env_steps_per_s": env.num_envs * steps / elapsed, "ms_per_step": 1e3 * elapsed / steps}
  if "foothold" in env.command_manager.active_terms:
    command = env.command_manager.get_term("foothold")
    command.cfg.sync_planner_timing = True
    planner_ms = []
    for _ in range(min(steps, 50)):
      env.step(actions)
      planner_ms.append(command.planner_ms)
    out["planner_ms_per_step"] = sum(planner_ms) / len(planner_ms)
  env.close()
  return out


def _bench_robot(robot, args: BenchEnvArgs, device: str) -> dict:
  """Both tasks of one robot: {"tasks": {task id: throughput}, "ratio": FastStair / velocity}."""
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  results = {}
  for name, make in (
    (robot.velocity_task_id, lambda: robot.velocity_env_cfg(False)),
    (f"FastStair-Pretrain-{robot.name.upper()}", lambda: stairs_env_cfg(robot, "pretrain")),
  ):
    cfg = make()
    cfg.scene.num_envs = args.num_envs
    print(f"[bench env] {name}: building {args.num_envs} envs on {device} ...", flush=True)
    results[name] = _throughput(cfg, device, args.steps, args.warmup)
    r = results[name]
    extra = f", planner {r['planner_ms_per_step']:.2f} ms" if "planner_ms_per_step" in r else ""
    print(
      f"[bench env] {name}: {r['env_steps_per_s']:.0f} env-steps/s "
      f"({r['ms_per_step']:.2f} ms per step{extra})",
      flush=True,
    )
  base, ours = (results[k]["env_steps_per_s"] for k in results)
  return {"tasks": results, "ratio": ours / base}


def bench_env(args: BenchEnvArgs) -> dict:
  from faststair.rl.launch import resolve_device
  from faststair.robots import robot_spec

  if args.num_envs < 1 or args.steps < 1:
    raise ValueError(f"--num-envs and --steps must be >= 1, got {args.num_envs}, {args.steps}")
  device = resolve_device(args.device)
  robot = robot_spec(args.robot, args.robot_description)
  summary = {"device": device, "num_envs": args.num_envs, "robot": robot.name}
  summary.update(_bench_robot(robot, args, device))
  if robot.name != "g1" and args.beside_g1:
    g1 = _bench_robot(robot_spec("g1"), args, device)
    ours, ref = (
      r["tasks"][f"FastStair-Pretrain-{n.upper()}"]["env_steps_per_s"]
      for r, n in ((summary, robot.name), (g1, "g1"))
    )
    summary["g1"] = {**g1, "faststair_throughput_vs_g1": ours / ref}
    print(
      f"[bench env] FastStair task at N={args.num_envs}: {robot.name} {ours:.0f}, g1 {ref:.0f} "
      f"env-steps/s ({robot.name}/g1 {ours / ref:.3f})"
    )
  if args.out is not None:
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=2) + "\n")
  print(
    f"ratio FastStair/{robot.velocity_task_id} env-steps/s at N={args.num_envs}: "
    f"{summary['ratio']:.3f}"
  )
  return summary
