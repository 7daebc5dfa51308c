"""`faststair train <stage>`: PPO on the stair task through mjlab's rsl_rl runner.

Each stage writes ``RUN_DIR/<stage>/``: the resolved configs of its last launch
(``params/env.yaml``, ``params/agent.yaml``), every launch's run options
(``params/launches.json``, `RunLaunches`), its `PolicyContract` (``contract.json``: what the
checkpoints are and what a deployment needs), tensorboard events and ``model_<iter>.pt``
checkpoints, written atomically. ``--resume`` continues from the newest checkpoint to the
requested total.

Stage initialisation (paper Sec. III-B): the experts start from the stage-1 checkpoint
(actor, critic and normalisers; a fresh optimiser); the LoRA stage loads both experts into
the dual-expert actor (frozen, adapters at zero) and its critic (see `_init_fused`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from faststair.engines import check_threads, make_env, resolve_engine
from faststair.rl.checkpoints import (
  Checkpoint,
  latest_checkpoint,
  load_checkpoint,
  resumable_checkpoint,
)
from faststair.rl.contract import PolicyContract, contract_path
from faststair.rl.launch import (
  GpuIds,
  LaunchPlan,
  launch_plan,
  launch_workers,
  worker_rank,
)
from faststair.rl.precision import Precision, check_update_precision, resolve_update_precision
from faststair.rl.progress import PROGRESS_FILE, restart_at
from faststair.rl.recipe import ChunkRecipe, Launch, RunLaunches
from faststair.rl.run_options import EnvCount, MotionClips, RunDir, RunOptions, TimeBudget
from faststair.robots import robot_spec
from faststair.tasks.stages import (
  AMP,
  BASELINE,
  EXPERT_HIGH,
  EXPERT_LOW,
  LORA,
  PRETRAIN,
  STAGE1_ONLY,
  Stage,
  StageSpec,
)
from faststair.utils.clock import process_started_monotonic
from faststair.utils.errors import FastStairInputError
from faststair.utils.lock import run_dir_lock

if TYPE_CHECKING:
  from faststair.rl.runner import RunnerHook
  from faststair.robots.spec import RobotSpec


@dataclass(kw_only=True)
class TrainArgs(RunOptions, RunDir, EnvCount, TimeBudget):
  """Options shared by every training stage: the run's (`RunOptions`, the envs, the run
  directory) and these."""

  iterations: int = 3000
  """Total PPO iterations of this stage (24 env steps each); with --resume, the total."""
  resume: bool = False
  """Continue from the newest checkpoint in RUN_DIR/<stage>/."""
  save_interval: int = 50
  """Iterations between checkpoints (the final one is always written)."""
  gpu_ids: GpuIds = "auto"
  """GPUs, as mjlab's train takes them: indices into CUDA_VISIBLE_DEVICES, all, or None (the
  CPU). More than one trains data-parallel, one torchrunx worker per GPU (each with
  --num-envs envs). auto: --device decides, one process."""

  def check_stage_inputs(self) -> None:
    """The options a stage adds to these, checked before anything is built (none here)."""

  def apply_stage_options(self, agent_cfg) -> None:
    """Write the options a stage adds into its PPO config `agent_cfg` (none here)."""


@dataclass(kw_only=True)
class TrainPretrainArgs(TrainArgs):
  """Stage 1: the safety-first base policy (heavy foothold reward, Table I column 1)."""

  def run(self) -> Path:
    return train_stage(PRETRAIN, self)


@dataclass(kw_only=True)
class TrainExpertLowArgs(TrainArgs):
  """Stage 2: the low-speed expert, v_x in [-0.3, 0.8] m/s, from the stage-1 checkpoint."""

  init: Path
  """Stage-1 (pretrain) checkpoint to start from."""

  def run(self) -> Path:
    return train_stage(EXPERT_LOW, self, {"pretrain": self.init})


@dataclass(kw_only=True)
class TrainExpertHighArgs(TrainArgs):
  """Stage 2: the high-speed expert, v_x in [0.8, 1.6] m/s, from the stage-1 checkpoint."""

  init: Path
  """Stage-1 (pretrain) checkpoint to start from."""

  def run(self) -> Path:
    return train_stage(EXPERT_HIGH, self, {"pretrain": self.init})


@dataclass(kw_only=True)
class TrainLoraArgs(TrainArgs):
  """Stage 3: fuse both experts with LoRA adapters and fine-tune over [-0.3, 1.6] m/s."""

  low: Path
  """Low-speed expert checkpoint."""
  high: Path
  """High-speed expert checkpoint."""

  def run(self) -> Path:
    return train_stage(LORA, self, {"expert-low": self.low, "expert-high": self.high})


@dataclass(kw_only=True)
class TrainBaselineArgs(TrainArgs):
  """Baseline (Sec. IV-E): no foothold guidance, 2x parameters, full speed range."""

  def run(self) -> Path:
    return train_stage(BASELINE, self)


@dataclass(kw_only=True)
class TrainStage1OnlyArgs(TrainArgs):
  """Ablation (Sec. IV-E): stage 1 only, 2x parameters, full speed range."""

  def run(self) -> Path:
    return train_stage(STAGE1_ONLY, self)


@dataclass(kw_only=True)
class TrainAmpArgs(TrainArgs, MotionClips):
  """AMP baseline (Sec. IV-E): the Baseline with a style reward from G1 motion clips.

  The Baseline's task (no foothold guidance, 2x parameters, full speed range) with an
  adversarial motion-prior style reward from reference clips (Peng et al. 2021)."""

  def check_stage_inputs(self) -> None:
    self.check_motions()

  def apply_stage_options(self, agent_cfg) -> None:
    from faststair.rl.amp_ppo import AmpSettings

    settings = AmpSettings.from_dict(agent_cfg.algorithm.amp_cfg)
    agent_cfg.algorithm.amp_cfg = AmpSettings(
      motions=self.motions, discriminator=settings.discriminator
    ).to_dict()

  def run(self) -> Path:
    return train_stage(AMP, self)


def stage_train_args(spec: StageSpec, motions: Path | None, **options) -> TrainArgs:
  """The arguments `chunk run` and `pipeline` train the stage `spec` with: `options` (the
  `TrainArgs` fields), and for a stage that learns from clips (the AMP baseline) the clips
  `motions` (`TrainAmpArgs`); the other stages take none, so a pipeline's clips reach its AMP
  stage alone. The callers check them first (`MotionClips.check_motions_for`)."""
  if spec.style_from_motions:
    return TrainAmpArgs(motions=motions, **options)
  return TrainArgs(**options)


def _remove_orphans(stage_dir: Path) -> None:
  """Temporaries of saves that a kill -9 interrupted (``atomic_path`` names them
  ``.<name>.<random>.tmp``): up to a checkpoint's size each, and never renamed into place."""
  for tmp in Path(stage_dir).glob(".model_*.pt.*.tmp"):
    print(f"[faststair] removing {tmp.name}, left by an interrupted save", flush=True)
    tmp.unlink(missing_ok=True)


def train_stage(
  spec: StageSpec,
  args: TrainArgs,
  inits: dict[str, Path] | None = None,
  *,
  started: float | None = None,
  on_checkpoint: Callable[[Path], None] | None = None,
  hooks: Sequence[RunnerHook] = (),
) -> Path:
  """Train the stage `spec` (initialised from `inits`, stage name -> checkpoint); returns the
  final checkpoint. The stage is resolved once, by the caller (``faststair.tasks.stages``'
  specs, or a name's from `stage_spec`), and handed down typed to the task, PPO and contract.

  `started` (``time.monotonic()``) is when the ``--max-minutes`` budget began: this process's
  start, or the launcher's for a torchrunx worker. `on_checkpoint` is called with each
  checkpoint rank 0 has written (a GPU chunk refreshes its return with it). `hooks` run after
  training's own (`faststair.rl.hooks`), in every worker (`faststair bench env` times whole
  iterations with one)."""
  started = process_started_monotonic() if started is None else started
  _, _, world = worker_rank()
  inits = dict(inits or {})
  plan = launch_plan(args.gpu_ids, args.device) if world == 1 else None
  # The engine and its threads are checked for the device the plan chose (a torchrunx worker's
  # is a GPU): before the stage directory is touched.
  resolve_engine(args.engine, plan.device if plan is not None else "cuda")
  check_threads(args.threads)
  if plan is None or plan.workers == 1:
    # A multi-GPU launcher leaves it to its workers (no CUDA context in the launching process).
    warning = check_update_precision(args.update_precision, plan.device if plan else "cuda")
    if warning:
      print(f"[faststair] warning: {warning}", flush=True)
  stage_dir = (args.run_dir / spec.name).resolve()
  checked = _check_inputs(spec, args, inits, stage_dir)
  # One writer per stage directory, taken by the launching process (held over a torchrunx
  # launch too, whose workers then need none).
  with run_dir_lock(stage_dir) if world == 1 else contextlib.nullcontext():
    if plan is not None and plan.workers > 1:
      return launch_workers(
        plan, _train_worker, spec, args, inits, started, on_checkpoint, tuple(hooks)
      )
    return _train_stage(spec, args, inits, stage_dir, plan, started, checked, on_checkpoint, hooks)


@dataclass(frozen=True)
class _Checked:
  """What `_check_inputs` resolved: the robot and the contracts of the inits (by stage)."""

  robot: RobotSpec
  init_contracts: dict[str, PolicyContract]


def _check_inputs(
  spec: StageSpec, args: TrainArgs, inits: dict[str, Path], stage_dir: Path
) -> _Checked:
  """Everything checkable before the stage directory is touched: the options, the run
  directory's path, the robot and each init (contract, rate, loadability, weights vs contract)."""
  from faststair.utils.checks import require_dir_path

  stage = spec.name
  args.check_budget()
  args.check()
  args.check_stage_inputs()
  if args.num_envs < 1 or args.iterations < 1 or args.save_interval < 1:
    raise FastStairInputError(
      f"--num-envs, --iterations and --save-interval must be >= 1, got "
      f"{args.num_envs}, {args.iterations}, {args.save_interval}"
    )
  require_dir_path("--run-dir", stage_dir)
  if set(inits) != set(spec.init_from):
    raise FastStairInputError(
      f"stage {stage!r} starts from {list(spec.init_from)}, got {list(inits)}"
    )
  robot = robot_spec(
    args.robot, args.robot_description or _recorded_description(args, stage_dir, inits)
  )
  init_contracts = {}
  for s, path in inits.items():
    contract = PolicyContract.of_checkpoint(path).require(
      path, stage=s, robot=robot.name, control_dt=robot.control_dt, for_what=f"stage {stage!r}"
    )
    # Damaged, foreign or of another contract: said now, not after the env build.
    contract.check_weights(load_checkpoint(path), path)
    init_contracts[s] = contract
  if spec.fuses_experts:
    _check_experts_match(init_contracts)
  return _Checked(robot=robot, init_contracts=init_contracts)


def _train_stage(
  spec: StageSpec,
  args: TrainArgs,
  inits: dict[str, Path],
  stage_dir: Path,
  plan: LaunchPlan | None,
  started: float,
  checked: _Checked,
  on_checkpoint: Callable[[Path], None] | None = None,
  extra_hooks: Sequence[RunnerHook] = (),
) -> Path:
  """One process's training of the stage `spec`: where it resumes, its configs, its env, its
  runner and hooks, then rsl_rl's loop. Returns the final checkpoint (rank 0) or `stage_dir`."""
  from mjlab.rl import RslRlVecEnvWrapper

  from faststair.rl.hooks import BudgetHook, CheckpointCallback, ProgressHook
  from faststair.rl.runner import FastStairRunner

  stage, robot = spec.name, checked.robot
  rank, local_rank, _ = worker_rank()
  device = plan.device if plan is not None else f"cuda:{local_rank}"
  engine = resolve_engine(args.engine, device)
  if rank == 0:
    _remove_orphans(stage_dir)
  previous, resumed = _resume_point(stage, args, stage_dir, robot)
  start_iter = previous.iteration + 1 if (args.resume and previous) else 0
  if start_iter >= args.iterations:
    print(f"[faststair] {stage}: {start_iter} of {args.iterations} iterations already done")
    return previous.path
  precision = resolve_update_precision(args.update_precision, device)
  env_cfg, agent_cfg = _stage_cfgs(spec, args, checked, resumed, inits, start_iter, precision)
  if rank == 0:
    if args.update_precision == "auto":
      print(f"[faststair] {stage}: --update-precision auto: {precision} on {device}", flush=True)
    print(
      f"[faststair] {stage}: building {args.num_envs} envs on {device} ({engine} engine) ...",
      flush=True,
    )
  env = make_env(env_cfg, device, engine=engine, threads=args.threads, verbose=args.verbose)
  vec_env = RslRlVecEnvWrapper(env, clip_actions=agent_cfg.clip_actions)
  _write_run_files(spec, checked, stage_dir, env, env_cfg, agent_cfg, inits)
  if rank == 0:  # what this launch trains its iterations with (`faststair chunk adopt` reads it)
    # Its actor is its own only from iteration 0 without inits (a resume loads the checkpoint's,
    # with or without a contract).
    fresh = start_iter == 0 and not inits
    recipe = ChunkRecipe.of(args, fresh_actor=fresh, precision=precision)
    RunLaunches.append(
      stage_dir, Launch(first_iteration=start_iter, num_envs=args.num_envs, recipe=recipe)
    )
  budget = BudgetHook(started, 60.0 * args.max_minutes) if args.max_minutes is not None else None
  hooks = [ProgressHook(env, stage_dir, stage), *([budget] if budget is not None else [])]
  hooks += [CheckpointCallback(on_checkpoint)] if on_checkpoint is not None and rank == 0 else []
  runner = FastStairRunner(
    vec_env, asdict(agent_cfg), str(stage_dir), device, verbose=args.verbose,
    hooks=[*hooks, *extra_hooks],
  )  # fmt: skip
  _initialise(runner, spec, args, inits, previous if start_iter else None, device)
  if rank == 0:
    restart_at(stage_dir / PROGRESS_FILE, start_iter)
  runner.learn(num_learning_iterations=args.iterations - start_iter, init_at_random_ep_len=True)
  if runner.stopped_at is not None and budget is not None:
    _say_budget_stop(stage, args, runner.stopped_at, budget.elapsed_s)
  env.close()
  if rank != 0:
    return stage_dir  # rank 0 writes the checkpoints (and returns the final one)
  final = latest_checkpoint(stage_dir)
  assert final is not None
  print(f"[faststair] {stage}: final checkpoint {final.path}")
  return final.path


def _say_budget_stop(stage: str, args: TrainArgs, stopped_at: int, elapsed_s: float) -> None:
  print(
    f"[faststair] {stage}: --max-minutes {args.max_minutes:g} reached after iteration "
    f"{stopped_at} ({elapsed_s:.0f} s); wrote model_{stopped_at}.pt, continue with --resume",
    flush=True,
  )


def _resume_point(
  stage: Stage, args: TrainArgs, stage_dir: Path, robot
) -> tuple[Checkpoint | None, PolicyContract | None]:
  """(the checkpoint this run continues, read when resumed; its contract), each None for a
  fresh start. A stage directory with checkpoints and no ``--resume`` is refused: nothing is
  overwritten."""
  previous = resumable_checkpoint(stage_dir) if args.resume else latest_checkpoint(stage_dir)
  resumed: PolicyContract | None = None
  if args.resume and previous is not None and contract_path(stage_dir).is_file():
    # The run being resumed is this stage's, robot's and rate's, and its weights are what its
    # contract says: checked before the env is built and the contract rewritten.
    resumed = PolicyContract.of_checkpoint(previous.path).require(
      previous.path, stage=stage, robot=robot.name, control_dt=robot.control_dt,
      for_what=f"resuming stage {stage!r}",
    )  # fmt: skip
    resumed.check_weights(previous.loaded().state, previous.path)
  if previous is not None and not args.resume:
    raise FastStairInputError(
      f"{stage_dir} already holds {previous.path.name}; pass --resume to continue it, or choose "
      "another --run-dir (nothing is overwritten)"
    )
  if args.resume and previous is None:
    print(f"[faststair] --resume: no checkpoint in {stage_dir} yet, starting fresh")
  return previous, resumed


def _stage_cfgs(
  spec: StageSpec,
  args: TrainArgs,
  checked: _Checked,
  resumed: PolicyContract | None,
  inits: dict[str, Path],
  start_iter: int,
  precision: Precision,
):
  """The env and PPO configs of this process's run of the stage `spec` (resolved: both are
  dumped), its update in `precision` (``--update-precision`` resolved on its device)."""
  from faststair.rl.ppo_cfg import stairs_ppo_cfg
  from faststair.tasks.stairs_env_cfg import (
    add_gait_contact_reward,
    scale_disturbances,
    stairs_env_cfg,
  )

  rank, _, _ = worker_rank()
  robot = checked.robot
  env_cfg = scale_disturbances(stairs_env_cfg(robot, spec), args.disturbances)
  env_cfg = add_gait_contact_reward(env_cfg, args.gait_contact_weight)
  env_cfg = args.walk.apply(env_cfg)
  env_cfg.scene.num_envs = args.num_envs
  # Each GPU worker its own seed, as in mjlab's train (different rollouts per rank), and each
  # resume another one: a chunked run would otherwise replay the same random streams.
  env_cfg.seed = args.seed + rank + start_iter
  if resumed is not None:
    # The networks the checkpoint holds, whatever today's defaults are.
    agent_cfg = resumed.runner_cfg()
  else:
    agent_cfg = stairs_ppo_cfg(spec, robot.name, robot.control_dt)
    if spec.fuses_experts:
      # Each branch is an expert: the experts' own networks.
      low = checked.init_contracts[spec.init_from[0]]
      agent_cfg.actor.hidden_dims = tuple(low.actor.hidden_dims)
      agent_cfg.critic.hidden_dims = tuple(low.critic_hidden_dims)
  if resumed is None and not inits and args.init_std is not None:
    agent_cfg.actor.distribution_cfg = {
      **agent_cfg.actor.distribution_cfg,
      "init_std": args.init_std,
    }
  agent_cfg.algorithm.update_precision = precision
  args.ppo.apply(agent_cfg, args.num_envs)
  args.apply_stage_options(agent_cfg)
  agent_cfg.seed = env_cfg.seed
  agent_cfg.max_iterations = args.iterations
  agent_cfg.save_interval = args.save_interval
  return env_cfg, agent_cfg


def _write_run_files(
  spec: StageSpec,
  checked: _Checked,
  stage_dir: Path,
  env,
  env_cfg,
  agent_cfg,
  inits: dict[str, Path],
) -> None:
  """The resolved configs (``params/env.yaml``, ``params/agent.yaml``) and the stage's
  `PolicyContract`, once the env tells the observation layout (rank 0 writes). An init whose
  observations or actions differ from this task's is refused here, before any training."""
  from mjlab.utils.os import dump_yaml

  rank, _, _ = worker_rank()
  contract = PolicyContract.from_env(checked.robot, spec, env, agent_cfg, inits)
  for s, c in checked.init_contracts.items():
    if (c.actor_obs_layout, c.action_dim) != (contract.actor_obs_layout, contract.action_dim):
      raise FastStairInputError(
        f"{inits[s]} has actor observations {c.actor_obs_layout} and {c.action_dim} actions, "
        f"this task has {contract.actor_obs_layout} and {contract.action_dim}"
      )
  stage_dir.mkdir(parents=True, exist_ok=True)
  if rank == 0:
    dump_yaml(stage_dir / "params" / "env.yaml", asdict(env_cfg))
    dump_yaml(stage_dir / "params" / "agent.yaml", asdict(agent_cfg))
    contract.write(stage_dir)


def _initialise(
  runner, spec: StageSpec, args: TrainArgs, inits: dict[str, Path], previous, device: str
) -> None:
  """The runner's starting weights: the checkpoint it resumes (`previous`), else the fused
  experts (stage 3), else the stage it starts from (stage 2), else a fresh actor (its output
  layer shrunk by ``--output-init-gain``); then ``--ppo.learning-rate``, where given."""
  from faststair.rl.ppo_cfg import shrink_actor_output

  stage = spec.name
  if previous is not None:
    print(f"[faststair] resuming {stage} from {previous.path}")
    runner.load(str(previous.path), state=previous.loaded().state)
    runner.current_learning_iteration = previous.iteration + 1
  elif spec.fuses_experts:
    _init_fused(runner, inits, spec.init_from, device)
  elif inits:
    (path,) = inits.values()
    print(f"[faststair] {stage}: initialising actor and critic from {path}")
    runner.load(str(path), load_cfg={"actor": True, "critic": True}, map_location=device)
  elif args.output_init_gain != 1.0:
    shrink_actor_output(runner.alg.actor, args.output_init_gain)
  if args.ppo.learning_rate is not None:
    # A resume restored its checkpoint's adapted rate: the rate asked for replaces it.
    runner.alg.set_learning_rate(args.ppo.learning_rate)


def _train_worker(
  spec: StageSpec, args: TrainArgs, inits, started: float, on_checkpoint, hooks
) -> Path:
  """One torchrunx worker: the same stage on ``cuda:LOCAL_RANK``, the budget counted from the
  launcher's start."""
  return train_stage(spec, args, inits, started=started, on_checkpoint=on_checkpoint, hooks=hooks)


def _recorded_description(args: TrainArgs, stage_dir: Path, inits: dict[str, Path]) -> str | None:
  """The robot description recorded by the run being resumed or by the checkpoints this stage
  starts from (for robots read from a path), so later stages and resumes need not repeat
  ``--robot-description``. Only contracts of the same robot and paths that still exist count (a
  moved description falls back to the environment); the rest is checked later."""
  paths = [contract_path(stage_dir)] if args.resume else []
  paths += [contract_path(Path(p).parent) for p in inits.values()]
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
      raise FastStairInputError(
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
