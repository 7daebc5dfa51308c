"""`faststair train <stage>`: PPO on the stair task through mjlab's rsl_rl runner.

Each stage writes ``RUN_DIR/<stage>/``: the resolved configs (``params/env.yaml``,
``params/agent.yaml``), its `PolicyContract` (``kind.json``: what the checkpoints are and what
a deployment needs), tensorboard events and ``model_<iter>.pt`` checkpoints, written
atomically. ``--resume`` continues from the newest checkpoint to the requested total.

Stage initialisation (paper Sec. III-B): the experts start from the stage-1 checkpoint
(actor, critic and normalisers; a fresh optimiser); the LoRA stage loads both experts into
the dual-expert actor (frozen, adapters at zero) and its critic (see `_init_fused`).
"""

from __future__ import annotations

import contextlib
import math
import re
import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from faststair.engines import EngineOption, ThreadsOption, check_threads, make_env, resolve_engine
from faststair.rl.checkpoints import load_checkpoint
from faststair.rl.contract import CONTRACT_FILE, PolicyContract
from faststair.rl.launch import (
  GpuIds,
  LaunchPlan,
  launch_plan,
  launch_workers,
  worker_rank,
)
from faststair.rl.progress import PROGRESS_FILE, ProgressRow, append_row, progress_line, restart_at
from faststair.robots import RobotDescription, robot_spec
from faststair.tasks.stages import Stage, stage_spec
from faststair.utils.clock import process_started_monotonic
from faststair.utils.lock import run_dir_lock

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
  engine: EngineOption = "auto"
  threads: ThreadsOption = None
  run_dir: Path = Path("runs/faststair")
  """Run directory; this stage writes RUN_DIR/<stage>/."""
  resume: bool = False
  """Continue from the newest checkpoint in RUN_DIR/<stage>/."""
  robot: str = "g1"
  """Robot: g1 (mjlab's Unitree G1) or oli (LimX Oli, from --robot-description)."""
  robot_description: RobotDescription = None
  seed: int = 42
  init_std: float | None = None
  """Initial action std of a fresh actor (None: the recipe's 1.0). A resume keeps the
  checkpoint's."""
  output_init_gain: float = 1.0
  """Scale of a fresh actor's last-layer weights (bias zeroed when not 1): 0.01 starts the
  policy at the default pose (docs/learning.md). A resume keeps the checkpoint's weights."""
  save_interval: int = 50
  """Iterations between checkpoints (the final one is always written)."""
  gpu_ids: GpuIds = "auto"
  """GPUs, as mjlab's train takes them: indices into CUDA_VISIBLE_DEVICES, all, or None (the
  CPU). More than one trains data-parallel, one torchrunx worker per GPU (each with
  --num-envs envs). auto: --device decides, one process."""
  max_minutes: float | None = None
  """Wall-time budget [min], start-up included: the trainer writes a checkpoint and stops
  before the next iteration would overrun it; ``--resume`` continues it in the next job."""
  verbose: bool = False
  """Also print mjlab's and rsl_rl's output: manager tables, networks, a block per iteration."""


@dataclass(kw_only=True)
class TrainPretrainArgs(TrainArgs):
  """Stage 1: the safety-first base policy (heavy foothold reward, Table I column 1)."""

  def run(self) -> Path:
    return train_stage("pretrain", self)


@dataclass(kw_only=True)
class TrainExpertLowArgs(TrainArgs):
  """Stage 2: the low-speed expert, v_x in [-0.3, 0.8] m/s, from the stage-1 checkpoint."""

  init: Path
  """Stage-1 (pretrain) checkpoint to start from."""

  def run(self) -> Path:
    return train_stage("expert-low", self, {"pretrain": self.init})


@dataclass(kw_only=True)
class TrainExpertHighArgs(TrainArgs):
  """Stage 2: the high-speed expert, v_x in [0.8, 1.6] m/s, from the stage-1 checkpoint."""

  init: Path
  """Stage-1 (pretrain) checkpoint to start from."""

  def run(self) -> Path:
    return train_stage("expert-high", self, {"pretrain": self.init})


@dataclass(kw_only=True)
class TrainLoraArgs(TrainArgs):
  """Stage 3: fuse both experts with LoRA adapters and fine-tune over [-0.3, 1.6] m/s."""

  low: Path
  """Low-speed expert checkpoint."""
  high: Path
  """High-speed expert checkpoint."""

  def run(self) -> Path:
    return train_stage("lora", self, {"expert-low": self.low, "expert-high": self.high})


@dataclass(kw_only=True)
class TrainBaselineArgs(TrainArgs):
  """Baseline (Sec. IV-E): no foothold guidance, 2x parameters, full speed range."""

  def run(self) -> Path:
    return train_stage("baseline", self)


@dataclass(kw_only=True)
class TrainStage1OnlyArgs(TrainArgs):
  """Ablation (Sec. IV-E): stage 1 only, 2x parameters, full speed range."""

  def run(self) -> Path:
    return train_stage("stage1-only", self)


def checkpoints(stage_dir: Path) -> list[tuple[int, Path]]:
  """(iteration, ``model_<iter>.pt``) of `stage_dir`, newest first."""
  paths = Path(stage_dir).glob("model_*.pt")
  return sorted(((int(m[1]), p) for p in paths if (m := CHECKPOINT.match(p.name))), reverse=True)


def latest_checkpoint(stage_dir: Path) -> tuple[Path, int] | None:
  """The newest ``model_<iter>.pt`` in `stage_dir` and its iteration, or None."""
  found = checkpoints(stage_dir)
  return (found[0][1], found[0][0]) if found else None


def resumable_checkpoint(stage_dir: Path) -> tuple[Path, int] | None:
  """The newest checkpoint of `stage_dir` that loads, and its iteration. A damaged newest one
  (a write cut short outside FastStair's atomic saves, a bad copy) is named, renamed to
  ``*.damaged`` and the one before it used; two damaged in a row is an error: nothing more is
  skipped without a word."""
  found = checkpoints(stage_dir)
  damaged = []
  for it, path in found[:2]:
    try:
      load_checkpoint(path)
    except ValueError as e:
      damaged.append((path, str(e)))
      continue
    for bad, why in damaged:
      # Renamed aside, kept for inspection: left in place it would become the stage's
      # "newest" checkpoint again (and the next stage's init) if this run ends before it.
      bad.rename(bad.with_name(bad.name + ".damaged"))
      print(f"[faststair] {why}; moved to {bad.name}.damaged, resuming from {path.name}")
    return path, it
  if damaged:
    raise ValueError(f"cannot resume {stage_dir}: " + "; ".join(w for _, w in damaged))
  return None


def _remove_orphans(stage_dir: Path) -> None:
  """Temporaries of saves that a kill -9 interrupted (``atomic_path`` names them
  ``.<name>.<random>.tmp``): up to a checkpoint's size each, and never renamed into place."""
  for tmp in Path(stage_dir).glob(".model_*.pt.*.tmp"):
    print(f"[faststair] removing {tmp.name}, left by an interrupted save", flush=True)
    tmp.unlink(missing_ok=True)


def train_stage(
  stage: Stage,
  args: TrainArgs,
  inits: dict[str, Path] | None = None,
  *,
  started: float | None = None,
  on_checkpoint: Callable[[Path], None] | None = None,
) -> Path:
  """Train `stage` (initialised from `inits`, stage -> checkpoint); returns the final checkpoint.

  `started` (``time.monotonic()``) is when the ``--max-minutes`` budget began: this process's
  start, or the launcher's for a torchrunx worker. `on_checkpoint` is called with each
  checkpoint rank 0 has written (a GPU chunk refreshes its return with it)."""
  started = process_started_monotonic() if started is None else started
  _, _, world = worker_rank()
  inits = dict(inits or {})
  plan = launch_plan(args.gpu_ids, args.device) if world == 1 else None
  # The engine and its threads are checked for the device the plan chose (a torchrunx worker's
  # is a GPU): before the stage directory is touched.
  resolve_engine(args.engine, plan.device if plan is not None else "cuda")
  check_threads(args.threads)
  stage_dir = (args.run_dir / stage).resolve()
  checked = _check_inputs(stage, args, inits, stage_dir)
  # One writer per stage directory, taken by the launching process (held over a torchrunx
  # launch too, whose workers then need none).
  with run_dir_lock(stage_dir) if world == 1 else contextlib.nullcontext():
    if plan is not None and plan.workers > 1:
      return launch_workers(plan, _train_worker, stage, args, inits, started, on_checkpoint)
    return _train_stage(stage, args, inits, stage_dir, plan, started, checked, on_checkpoint)


def _check_inputs(stage: Stage, args: TrainArgs, inits: dict[str, Path], stage_dir: Path):
  """Everything checkable before the stage directory is touched: the options, the run
  directory's path, the robot and each init (contract, rate, loadability, weights vs contract)."""
  from faststair.utils.checks import require_dir_path

  spec = stage_spec(stage)
  if args.max_minutes is not None and not args.max_minutes > 0:
    raise ValueError(f"--max-minutes must be > 0, got {args.max_minutes}")
  for option, value in (
    ("--init-std", args.init_std),
    ("--output-init-gain", args.output_init_gain),
  ):
    if value is not None and not 0 < value <= 10:
      raise ValueError(f"{option} must be in (0, 10], got {value}")
  if args.num_envs < 1 or args.iterations < 1 or args.save_interval < 1:
    raise ValueError(
      f"--num-envs, --iterations and --save-interval must be >= 1, got "
      f"{args.num_envs}, {args.iterations}, {args.save_interval}"
    )
  require_dir_path("--run-dir", stage_dir)
  if set(inits) != set(spec.init_from):
    raise ValueError(f"stage {stage!r} starts from {list(spec.init_from)}, got {list(inits)}")
  robot = robot_spec(
    args.robot, args.robot_description or _recorded_description(args, stage_dir, inits)
  )
  init_contracts = {}
  for s, path in inits.items():
    contract = PolicyContract.of_checkpoint(path).require(
      path, stage=s, robot=robot.name, control_dt=robot.control_dt, for_what=f"stage {stage!r}"
    )
    # Damaged, foreign or of another kind: said now, not after the env build.
    contract.check_weights(load_checkpoint(path), path)
    init_contracts[s] = contract
  if spec.fuses_experts:
    _check_experts_match(init_contracts)
  return spec, robot, init_contracts


def _train_stage(
  stage: Stage,
  args: TrainArgs,
  inits: dict[str, Path],
  stage_dir: Path,
  plan: LaunchPlan | None,
  started: float,
  checked: tuple,
  on_checkpoint: Callable[[Path], None] | None = None,
) -> Path:
  rank, local_rank, _ = worker_rank()
  spec, robot, init_contracts = checked
  device = plan.device if plan is not None else f"cuda:{local_rank}"
  engine = resolve_engine(args.engine, device)
  if rank == 0:
    _remove_orphans(stage_dir)
  previous = resumable_checkpoint(stage_dir) if args.resume else latest_checkpoint(stage_dir)
  resumed: PolicyContract | None = None
  if args.resume and previous is not None and (stage_dir / CONTRACT_FILE).is_file():
    # The run being resumed is this stage's, robot's and rate's, and its weights are what its
    # contract says: checked before the env is built and kind.json rewritten.
    resumed = PolicyContract.of_checkpoint(previous[0]).require(
      previous[0], stage=stage, robot=robot.name, control_dt=robot.control_dt,
      for_what=f"resuming stage {stage!r}",
    )  # fmt: skip
    resumed.check_weights(load_checkpoint(previous[0]), previous[0])
  if previous is not None and not args.resume:
    raise ValueError(
      f"{stage_dir} already holds {previous[0].name}; pass --resume to continue it, or choose "
      "another --run-dir (nothing is overwritten)"
    )
  if args.resume and previous is None:
    print(f"[faststair] --resume: no checkpoint in {stage_dir} yet, starting fresh")
  start_iter = previous[1] + 1 if (args.resume and previous) else 0
  if start_iter >= args.iterations:
    print(f"[faststair] {stage}: {start_iter} of {args.iterations} iterations already done")
    return previous[0]

  from mjlab.rl import RslRlVecEnvWrapper
  from mjlab.utils.os import dump_yaml

  from faststair.rl.ppo_cfg import shrink_actor_output, stairs_ppo_cfg
  from faststair.rl.runner import FastStairRunner
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  env_cfg = stairs_env_cfg(robot, stage)
  env_cfg.scene.num_envs = args.num_envs
  # Each GPU worker its own seed, as in mjlab's train (different rollouts per rank), and each
  # resume another one: a chunked run would otherwise replay the same random streams.
  env_cfg.seed = args.seed + rank + start_iter
  if resumed is not None:
    # The networks the checkpoint holds, whatever today's defaults are.
    agent_cfg = resumed.runner_cfg()
  else:
    agent_cfg = stairs_ppo_cfg(stage, robot.name, robot.control_dt)
    if spec.fuses_experts:
      # Each branch is an expert: the experts' own networks.
      low = init_contracts[spec.init_from[0]]
      agent_cfg.actor.hidden_dims = tuple(low.actor.hidden_dims)
      agent_cfg.critic.hidden_dims = tuple(low.critic_hidden_dims)
  fresh = resumed is None and not inits
  if fresh and args.init_std is not None:
    agent_cfg.actor.distribution_cfg = {
      **agent_cfg.actor.distribution_cfg,
      "init_std": args.init_std,
    }
  agent_cfg.seed = env_cfg.seed
  agent_cfg.max_iterations = args.iterations
  agent_cfg.save_interval = args.save_interval

  if rank == 0:
    print(
      f"[faststair] {stage}: building {args.num_envs} envs on {device} ({engine} engine) ...",
      flush=True,
    )
  env = make_env(env_cfg, device, engine=engine, threads=args.threads, verbose=args.verbose)
  vec_env = RslRlVecEnvWrapper(env, clip_actions=agent_cfg.clip_actions)
  stage_dir.mkdir(parents=True, exist_ok=True)
  if rank == 0:
    dump_yaml(stage_dir / "params" / "env.yaml", asdict(env_cfg))
    dump_yaml(stage_dir / "params" / "agent.yaml", asdict(agent_cfg))
  train_cfg = asdict(agent_cfg)
  contract = PolicyContract.from_env(robot, stage, env, agent_cfg, inits)
  for s, c in init_contracts.items():
    if (c.actor_obs_layout, c.action_dim) != (contract.actor_obs_layout, contract.action_dim):
      raise ValueError(
        f"{inits[s]} has actor observations {c.actor_obs_layout} and {c.action_dim} actions, "
        f"this task has {contract.actor_obs_layout} and {contract.action_dim}"
      )
  if rank == 0:
    contract.write(stage_dir)

  runner = FastStairRunner(vec_env, train_cfg, str(stage_dir), device, verbose=args.verbose)
  if start_iter:
    print(f"[faststair] resuming {stage} from {previous[0]}")
    runner.load(str(previous[0]))
    runner.current_learning_iteration = start_iter
  elif spec.fuses_experts:
    _init_fused(runner, inits, spec.init_from, device)
  elif inits:
    (path,) = inits.values()
    print(f"[faststair] {stage}: initialising actor and critic from {path}")
    runner.load(str(path), load_cfg={"actor": True, "critic": True}, map_location=device)
  elif args.output_init_gain != 1.0:
    shrink_actor_output(runner.alg.actor, args.output_init_gain)
  if rank == 0:
    restart_at(stage_dir / PROGRESS_FILE, start_iter)
  _print_progress_lines(runner, env, stage_dir, stage)
  if on_checkpoint is not None and rank == 0:
    save = runner.save

    def save_and_report(path, infos=None):
      save(path, infos)
      on_checkpoint(Path(path))

    runner.save = save_and_report
  if args.max_minutes is not None:
    _stop_within(runner, stage_dir, started, 60.0 * args.max_minutes)
  try:
    runner.learn(num_learning_iterations=args.iterations - start_iter, init_at_random_ep_len=True)
  except _BudgetSpent as stop:
    if runner.logger.writer is not None:
      runner.logger.writer.close()
    print(
      f"[faststair] {stage}: --max-minutes {args.max_minutes:g} reached after iteration "
      f"{stop.iteration} ({stop.elapsed_s:.0f} s); wrote {stop.path.name}, continue with "
      "--resume",
      flush=True,
    )
  env.close()
  if rank != 0:
    return stage_dir  # rank 0 writes the checkpoints (and returns the final one)
  final = latest_checkpoint(stage_dir)
  assert final is not None
  print(f"[faststair] {stage}: final checkpoint {final[0]}")
  return final[0]


def _train_worker(stage: Stage, args: TrainArgs, inits, started: float, on_checkpoint) -> Path:
  """One torchrunx worker: the same stage on ``cuda:LOCAL_RANK``, the budget counted from the
  launcher's start."""
  return train_stage(stage, args, inits, started=started, on_checkpoint=on_checkpoint)


class _BudgetSpent(Exception):
  """Raised from the per-iteration log once the next iteration would overrun the budget."""

  def __init__(self, iteration: int, path: Path, elapsed_s: float):
    super().__init__(iteration)
    self.iteration, self.path, self.elapsed_s = iteration, path, elapsed_s


def _stop_within(runner, stage_dir: Path, started: float, budget_s: float) -> None:
  """After each iteration's log: if another iteration and a checkpoint write (each timed on
  the last one, with a 50 % margin) would not fit in `budget_s` since `started`, write
  ``model_<it>.pt`` and stop. Under torchrun the decision is rank 0's, broadcast, so every
  rank leaves the same iteration (a rank that stopped alone would hang the others' all-reduce);
  only rank 0 writes."""
  log = runner.logger.log
  save = runner.save
  save_s = [5.0]
  """The last checkpoint write's seconds (5 s until one is timed)."""

  def timed_save(path, infos=None):
    t = time.monotonic()
    save(path, infos)
    save_s[0] = time.monotonic() - t

  runner.save = timed_save

  def log_then_check(*, it, collect_time, learn_time, **kw):
    log(it=it, collect_time=collect_time, learn_time=learn_time, **kw)
    elapsed = time.monotonic() - started
    stop = elapsed + 1.5 * (collect_time + learn_time + save_s[0]) >= budget_s
    if runner.is_distributed:
      import torch

      flag = torch.tensor([float(stop)], device=runner.device)
      torch.distributed.broadcast(flag, src=0)
      stop = bool(flag.item())
    if not stop:
      return
    path = stage_dir / f"model_{it}.pt"
    if runner.logger.writer is not None:
      runner.save(str(path))
    raise _BudgetSpent(it, path, time.monotonic() - started)

  runner.logger.log = log_then_check


def _recorded_description(args: TrainArgs, stage_dir: Path, inits: dict[str, Path]) -> str | None:
  """The robot description recorded by the run being resumed or by the checkpoints this stage
  starts from (for robots read from a path), so later stages and resumes need not repeat
  ``--robot-description``. Only contracts of the same robot and paths that still exist count (a
  moved description falls back to the environment); the rest is checked later."""
  paths = [stage_dir / CONTRACT_FILE] if args.resume else []
  paths += [Path(p).parent / CONTRACT_FILE for p in inits.values()]
  for path in paths:
    if path.is_file():
      contract = PolicyContract.read(path)
      recorded = contract.robot_description
      if contract.robot == args.robot and recorded and Path(recorded).is_dir():
        return recorded
  return None


def _check_experts_match(contracts: dict[str, PolicyContract]) -> None:
  low, high = contracts.values()
  for key in ("actor", "critic_hidden_dims", "actor_obs_dims", "action_dim"):
    if getattr(low, key) != getattr(high, key):
      raise ValueError(
        f"the experts differ in {key}: {low.stage} {getattr(low, key)} vs {high.stage} "
        f"{getattr(high, key)}"
      )


def _init_fused(runner, inits: dict[str, Path], order: tuple[str, ...], device: str) -> None:
  """Both experts (`order`: low-speed, high-speed) into the fused actor (frozen, adapters at
  zero: it reproduces them) and the dual critic. The critic starts from the two experts'
  critics behind the same switch, each trained in full: on each side of the switch it then
  values the very policy that acts there at the start of fine-tuning, which a single expert's
  critic would not across the boundary."""
  low = load_checkpoint(inits[order[0]], device)
  high = load_checkpoint(inits[order[1]], device)
  print(f"[faststair] fusing {inits[order[0]]} and {inits[order[1]]}")
  runner.alg.actor.load_experts(low["actor_state_dict"], high["actor_state_dict"])
  runner.alg.critic.load_experts(low["critic_state_dict"], high["critic_state_dict"])


def _print_progress_lines(runner, env, stage_dir: Path, stage: Stage) -> None:
  """After each iteration one FastStair line (`progress_line`: a progress bar, the ETA and the
  numbers that matter; rsl_rl's own block before it only with ``--verbose``) and the same
  numbers as a row of ``progress.csv`` (rank 0 only: the other ranks' loggers write nothing)."""
  import torch

  log = runner.logger.log
  cmd = env.command_manager.get_term("foothold")
  cuda = str(runner.device).startswith("cuda")
  nvml = _nvml_handle(runner.device) if cuda else None
  began: float | None = None
  """When this process's first iteration began (monotonic), for the ETA."""

  def log_and_summarise(
    *, it, start_it, total_it, collect_time, learn_time, loss_dict, learning_rate, **kw
  ):
    nonlocal began
    if began is None:
      began = time.monotonic() - (collect_time + learn_time)
    log(
      it=it,
      start_it=start_it,
      total_it=total_it,
      collect_time=collect_time,
      learn_time=learn_time,
      loss_dict=loss_dict,
      learning_rate=learning_rate,
      **kw,
    )
    steps = runner.cfg["num_steps_per_env"] * env.num_envs * runner.gpu_world_size
    runner.env_steps += steps
    runner.train_s += collect_time + learn_time
    if runner.logger.writer is None:
      return
    buf = runner.logger
    terrain = env.scene.terrain
    row = ProgressRow(
      iteration=it,
      env_steps=runner.env_steps,
      train_s=round(runner.train_s, 3),
      env_steps_per_s=steps / (collect_time + learn_time),
      mean_reward=statistics.mean(buf.rewbuffer) if buf.rewbuffer else math.nan,
      mean_episode_s=statistics.mean(buf.lenbuffer) * env.step_dt if buf.lenbuffer else math.nan,
      terrain_level=terrain.terrain_levels.float().mean().item() if terrain else math.nan,
      foothold_r=torch.exp(-10.0 * cmd.metrics["foot_to_reference_m"]).mean().item(),
      planner_ms=cmd.planner_ms,
      value_loss=loss_dict.get("value", math.nan),
      surrogate_loss=loss_dict.get("surrogate", math.nan),
      entropy=loss_dict.get("entropy", math.nan),
      learning_rate=float(learning_rate),
      action_std=runner.alg.get_policy().output_std.mean().item(),
      gpu_mem_peak_mib=torch.cuda.max_memory_allocated(runner.device) / 2**20 if cuda else math.nan,
      gpu_mem_used_mib=_nvml_used_mib(nvml),
      time=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    )
    append_row(stage_dir / PROGRESS_FILE, row)
    line = progress_line(
      stage,
      it,
      total_it,
      start=start_it,
      elapsed_s=time.monotonic() - began,
      env_steps_per_s=row.env_steps_per_s,
      mean_reward=row.mean_reward,
      terrain_level=row.terrain_level,
      foothold_r=row.foothold_r,
      planner_ms=row.planner_ms,
    )
    print(line, flush=True)

  runner.logger.log = log_and_summarise


def _nvml_handle(device: str):
  """An NVML handle of `device`'s GPU, or None where NVML (nvidia-ml-py) is not there."""
  try:
    import pynvml
    import torch

    pynvml.nvmlInit()
    # By UUID: NVML numbers the physical GPUs, torch those CUDA_VISIBLE_DEVICES lists.
    uuid = str(torch.cuda.get_device_properties(torch.device(device)).uuid)
    return pynvml.nvmlDeviceGetHandleByUUID(uuid if uuid.startswith("GPU-") else f"GPU-{uuid}")
  except Exception:  # device-wide memory is a nicety: training goes on without it
    return None


def _nvml_used_mib(handle) -> float:
  if handle is None:
    return math.nan
  import pynvml

  return pynvml.nvmlDeviceGetMemoryInfo(handle).used / 2**20
