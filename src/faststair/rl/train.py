"""`faststair train <stage>`: PPO on the stair task through mjlab's rsl_rl runner.

Each stage writes ``RUN_DIR/<stage>/``: the resolved configs (``params/env.yaml``,
``params/agent.yaml``), a ``kind.json`` that describes what the checkpoints are, tensorboard
events and ``model_<iter>.pt`` checkpoints (written atomically). ``--resume`` continues from
the newest checkpoint to the requested total number of iterations.
"""

from __future__ import annotations

import re
import statistics
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import torch

from faststair.robots import RobotSpec, robot_spec
from faststair.tasks.stages import Stage, stage_spec
from faststair.utils.io import write_json_atomic

CHECKPOINT = re.compile(r"^model_(\d+)\.pt$")


@dataclass(kw_only=True)
class TrainArgs:
  """Options shared by every training stage."""

  num_envs: int = 4096
  """Parallel environments (the paper: 4096)."""
  iterations: int = 3000
  """Total PPO iterations of this stage (24 env steps each); with --resume, the total."""
  device: str = "auto"
  """cpu, cuda, cuda:N, or auto (cuda when available)."""
  run_dir: Path = Path("runs/faststair")
  """Run directory; this stage writes RUN_DIR/<stage>/."""
  resume: bool = False
  """Continue from the newest checkpoint in RUN_DIR/<stage>/."""
  robot: str = "g1"
  """Robot (see faststair.robots)."""
  seed: int = 42
  save_interval: int = 50
  """Iterations between checkpoints (the final one is always written)."""


@dataclass(kw_only=True)
class TrainPretrainArgs(TrainArgs):
  """Stage 1: the safety-first base policy (heavy foothold reward, Table I column 1)."""

  def run(self) -> Path:
    return train_stage("pretrain", self)


def resolve_device(device: str) -> str:
  if device == "auto":
    return "cuda:0" if torch.cuda.is_available() else "cpu"
  if device.startswith("cuda") and not torch.cuda.is_available():
    raise SystemExit(f"--device {device}: no CUDA device is available here (use --device cpu)")
  if device != "cpu" and not device.startswith("cuda"):
    raise SystemExit(f"--device must be cpu, cuda, cuda:N or auto, got {device!r}")
  return device


def latest_checkpoint(stage_dir: Path) -> tuple[Path, int] | None:
  """The newest ``model_<iter>.pt`` in `stage_dir` and its iteration, or None."""
  found = [
    (int(m.group(1)), p) for p in stage_dir.glob("model_*.pt") if (m := CHECKPOINT.match(p.name))
  ]
  if not found:
    return None
  it, path = max(found)
  return path, it


def checkpoint_kind(robot: RobotSpec, stage: Stage, env) -> dict:
  """What a checkpoint of this run is: later stages refuse the wrong kind early."""
  om = env.unwrapped.observation_manager
  return {
    "format": "faststair-checkpoint/1",
    "stage": stage,
    "robot": robot.name,
    "actor_obs_terms": list(om.active_terms["actor"]),
    "actor_obs_dim": int(om.group_obs_dim["actor"][0]),
    "critic_obs_dim": int(om.group_obs_dim["critic"][0]),
    "action_dim": int(env.unwrapped.action_manager.total_action_dim),
  }


def train_stage(stage: Stage, args: TrainArgs) -> Path:
  """Train `stage`; returns the final checkpoint's path."""
  from mjlab.envs import ManagerBasedRlEnv
  from mjlab.rl import RslRlVecEnvWrapper
  from mjlab.utils.os import dump_yaml

  from faststair.rl.ppo_cfg import stairs_ppo_cfg
  from faststair.rl.runner import FastStairRunner
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  stage_spec(stage)
  robot = robot_spec(args.robot)
  device = resolve_device(args.device)
  if args.num_envs < 1 or args.iterations < 1 or args.save_interval < 1:
    raise SystemExit(
      f"--num-envs, --iterations and --save-interval must be >= 1, got "
      f"{args.num_envs}, {args.iterations}, {args.save_interval}"
    )
  stage_dir = (args.run_dir / stage).resolve()
  previous = latest_checkpoint(stage_dir)
  if previous is not None and not args.resume:
    raise SystemExit(
      f"{stage_dir} already holds {previous[0].name}; pass --resume to continue it, or choose "
      "another --run-dir (nothing is overwritten)"
    )
  if args.resume and previous is None:
    print(f"[faststair] --resume: no checkpoint in {stage_dir} yet, starting fresh")
  start_iter = previous[1] + 1 if (args.resume and previous) else 0
  if start_iter >= args.iterations:
    print(f"[faststair] {stage}: {start_iter} of {args.iterations} iterations already done")
    return previous[0]

  env_cfg = stairs_env_cfg(robot, stage)
  env_cfg.scene.num_envs = args.num_envs
  env_cfg.seed = args.seed
  agent_cfg = stairs_ppo_cfg(stage, robot.name)
  agent_cfg.seed = args.seed
  agent_cfg.max_iterations = args.iterations
  agent_cfg.save_interval = args.save_interval

  env = ManagerBasedRlEnv(cfg=env_cfg, device=device)
  vec_env = RslRlVecEnvWrapper(env, clip_actions=agent_cfg.clip_actions)
  stage_dir.mkdir(parents=True, exist_ok=True)
  dump_yaml(stage_dir / "params" / "env.yaml", asdict(env_cfg))
  dump_yaml(stage_dir / "params" / "agent.yaml", asdict(agent_cfg))
  write_json_atomic(stage_dir / "kind.json", checkpoint_kind(robot, stage, vec_env))

  runner = FastStairRunner(vec_env, asdict(agent_cfg), str(stage_dir), device)
  if start_iter:
    print(f"[faststair] resuming {stage} from {previous[0]}")
    runner.load(str(previous[0]))
    runner.current_learning_iteration = start_iter
  _print_progress_lines(runner, env)
  runner.learn(num_learning_iterations=args.iterations - start_iter, init_at_random_ep_len=True)
  env.close()
  final = latest_checkpoint(stage_dir)
  assert final is not None
  print(f"[faststair] {stage}: final checkpoint {final[0]}")
  return final[0]


def _print_progress_lines(runner, env) -> None:
  """After rsl_rl's per-iteration block, one FastStair line with the numbers that matter."""
  log = runner.logger.log
  cmd = env.command_manager.get_term("foothold")

  def log_and_summarise(*, it, collect_time, learn_time, **kw):
    log(it=it, collect_time=collect_time, learn_time=learn_time, **kw)
    steps = runner.cfg["num_steps_per_env"] * env.num_envs
    reward = statistics.mean(runner.logger.rewbuffer) if runner.logger.rewbuffer else float("nan")
    terrain = env.scene.terrain
    level = terrain.terrain_levels.float().mean().item() if terrain is not None else float("nan")
    foothold = torch.exp(-10.0 * cmd.metrics["foot_to_reference_m"]).mean().item()
    print(
      f"[faststair] it {it:5d}  {steps / (collect_time + learn_time):8.0f} env-steps/s  "
      f"reward {reward:8.3f}  terrain level {level:5.2f}  foothold r {foothold:.3f}  "
      f"planner {cmd.planner_ms:6.2f} ms/step  ({time.strftime('%H:%M:%S')})",
      flush=True,
    )

  runner.logger.log = log_and_summarise
