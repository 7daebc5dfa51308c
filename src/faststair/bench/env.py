"""`faststair bench env`: env-steps/s of the stair task beside mjlab's own rough velocity task,
and of the stair task on the MuJoCo C engine beside the same task on mjlab.

Every task is built for the same robot, number of environments and device, and stepped with
the same actions (``--actions policy``: N(0, 1) draws, as the recipe's fresh policy of std 1
draws them; ``zero``: the default pose), so the first ratio isolates what FastStair adds per
step (the 37 x 25 elevation-map ray cast, the planner, the swing reference and the extra terms)
and the second what the engine changes. On the MuJoCo C engine the step is split into phases:
physics (`mj_step`/`mj_forward` in the threads), sync (rows written into C and fields copied
out), rays (the terrain casts) and the rest (mjlab's managers: actions, observations, rewards,
terminations, events, commands, the planner among them). Each task also reports the resident
host memory its env added to the process (built and stepped), in GiB. With
``--ppo-iterations K`` the stair task also trains K whole PPO iterations of stage 1 on each
engine (`faststair train pretrain`, rollout and update, in a temporary run directory) and
reports their env steps per second of wall time.
The planner's ms/step is timed after the throughput, in steps CUDA-synchronised around the
planner call alone (so the stalls do not bias the throughput). For
a robot other than the G1 the G1's two tasks are timed too and reported beside it. On the
MuJoCo C engine with the ``peers`` extra installed, EnvPool's MuJoCo Playground G1 is timed at
the same N, threads and actions as an anchor (`faststair.bench.peers`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from faststair.engines import EngineOption, ThreadsOption
from faststair.rl.bench_result import BenchEnvResult, G1Throughput, RobotThroughput, TaskThroughput
from faststair.robots.spec import RobotDescription
from faststair.tasks.names import FOOTHOLD_COMMAND
from faststair.utils.errors import FastStairInputError


@dataclass(kw_only=True)
class BenchEnvArgs:
  """Throughput of the FastStair task vs mjlab's rough velocity task (same robot, N, device)."""

  num_envs: int = 64
  """Parallel environments."""
  device: str = "auto"
  """cpu, cuda, cuda:N or auto."""
  engine: EngineOption = "auto"
  threads: ThreadsOption = None
  robot: str = "g1"
  """Robot: g1 (mjlab's Unitree G1) or oli (LimX Oli, from --robot-description)."""
  robot_description: RobotDescription = None
  beside_g1: bool = True
  """For a robot other than the G1, also time the G1's two tasks and report both."""
  steps: int = 100
  """Timed env steps per task (after warm-up)."""
  warmup: int = 10
  actions: Literal["zero", "policy"] = "policy"
  """policy: N(0, 1) draws each step, as the recipe's fresh policy (std 1) acts in training;
  zero: the default pose (a standing robot: fewer contacts change)."""
  envpool: bool = True
  """On the MuJoCo C engine, also time EnvPool's Playground G1 at the same N, threads and
  actions when the ``peers`` extra is installed."""
  ppo_iterations: int = 0
  """Also time this many whole PPO iterations (rollout and update) of stage 1 on each engine of
  the stair task, the first left out as start-up: 0 (skip) or at least 2."""
  out: Path | None = None
  """Write the results as JSON here."""

  def run(self) -> BenchEnvResult:
    return bench_env(self)


def _action_source(kind: str, shape: tuple[int, int], device: str):
  """A function giving each step's actions ``[num_envs, A]``: zeros, or N(0, 1) draws."""
  import torch

  zeros = torch.zeros(shape, device=device)
  if kind == "zero":
    return lambda: zeros
  gen = torch.Generator(device=device).manual_seed(0)
  return lambda: torch.randn(shape, generator=gen, device=device)


def _throughput(
  cfg, device: str, steps: int, warmup: int, engine: str, threads, actions: str = "policy"
) -> TaskThroughput:
  import torch

  from faststair.bench.memory import release_freed_memory, resident_bytes
  from faststair.engines import make_env

  release_freed_memory()
  before = resident_bytes()
  env = make_env(cfg, device, engine=engine, threads=threads)
  env.reset()
  draw = _action_source(actions, (env.num_envs, env.action_manager.total_action_dim), device)
  sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
  for _ in range(warmup):
    env.step(draw())
  sync()
  phases = getattr(env.sim, "phase_s", None)
  if phases is not None:
    phases.clear()
  batches = [draw() for _ in range(steps)]  # drawn before the clock starts
  start = time.perf_counter()
  for a in batches:
    env.step(a)
  sync()
  elapsed = time.perf_counter() - start
  after = resident_bytes()
  memory_gib = None if before is None or after is None else (after - before) / 2**30
  ms_per_step = 1e3 * elapsed / steps
  phase_ms = None
  if phases is not None:
    phase_ms = {k: 1e3 * v / steps for k, v in phases.items()}
    phase_ms["managers"] = ms_per_step - sum(phase_ms.values())
  limit = None
  if engine == "mujoco":
    limit = env.sim.bare_step_rate(steps, env.cfg.decimation)
  planner_ms = None
  if FOOTHOLD_COMMAND in env.command_manager.active_terms:
    command = env.command_manager.get_term(FOOTHOLD_COMMAND)
    command.cfg.sync_planner_timing = True
    timed = []
    for _ in range(min(steps, 50)):
      env.step(draw())
      timed.append(command.planner_ms)
    planner_ms = sum(timed) / len(timed)
  env.close()
  return TaskThroughput(
    engine=engine,
    env_steps_per_s=env.num_envs * steps / elapsed,
    ms_per_step=ms_per_step,
    phase_ms_per_step=phase_ms,
    planner_ms_per_step=planner_ms,
    memory_gib=memory_gib,
    physics_limit_env_steps_per_s=limit,
  )


def _bench_robot(robot, args: BenchEnvArgs, device: str, engine: str) -> RobotThroughput:
  """The tasks of one robot, the ratio FastStair / velocity on mjlab and, with the mujoco
  engine, the engine ratio FastStair on mujoco / on mjlab."""
  from faststair.tasks.stages import PRETRAIN
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg
  from faststair.tasks.walk_levers import WalkLevers

  ours = f"FastStair-Pretrain-{robot.name.upper()}"

  def ours_cfg():  # stage 1 as `train` builds it by default: with the recipe's walk levers
    return WalkLevers().apply(stairs_env_cfg(robot, PRETRAIN))

  runs = [
    (robot.velocity_task_id, lambda: robot.velocity_env_cfg(False), "mjlab"),
    (ours, ours_cfg, "mjlab"),
  ]
  if engine == "mujoco":
    runs.append((f"{ours} (mujoco)", ours_cfg, "mujoco"))
  results = {}
  for name, make, on in runs:
    cfg = make()
    cfg.scene.num_envs = args.num_envs
    print(f"[bench env] {name}: building {args.num_envs} envs on {device} ...", flush=True)
    r = _throughput(cfg, device, args.steps, args.warmup, on, args.threads, args.actions)
    if args.ppo_iterations and name != robot.velocity_task_id:
      print(f"[bench env] {name}: {args.ppo_iterations} PPO iterations ...", flush=True)
      rate, split = _ppo_iterations(robot, args, device, on)
      r = replace(r, ppo_samples_per_s=rate, ppo_iteration_ms=split)
    results[name] = r
    extra = f", planner {r.planner_ms_per_step:.2f} ms" if r.planner_ms_per_step is not None else ""
    if r.memory_gib is not None:
      extra += f", {r.memory_gib:.2f} GiB resident"
    if r.phase_ms_per_step is not None:
      extra += "; ms per step: " + ", ".join(f"{k} {v:.1f}" for k, v in r.phase_ms_per_step.items())
    if r.physics_limit_env_steps_per_s is not None:
      extra += f"; bare mjbatch physics {r.physics_limit_env_steps_per_s:.0f} env-steps/s"
    if r.ppo_samples_per_s is not None:
      extra += f"; whole PPO iterations {r.ppo_samples_per_s:.0f} env-steps/s"
    if r.ppo_iteration_ms is not None:
      total = sum(v for k, v in r.ppo_iteration_ms.items() if "." not in k)
      extra += f", {total:.0f} ms each: " + ", ".join(
        f"{k} {v:.0f} ({100 * v / total:.0f} %)" for k, v in r.ppo_iteration_ms.items()
      )
    print(
      f"[bench env] {name}: {r.env_steps_per_s:.0f} env-steps/s "
      f"({r.ms_per_step:.2f} ms per step{extra})",
      flush=True,
    )
  rate = {k: v.env_steps_per_s for k, v in results.items()}
  ppo = {k: v.ppo_samples_per_s for k, v in results.items()}
  return RobotThroughput(
    tasks=results,
    ratio=rate[ours] / rate[robot.velocity_task_id],
    engine_ratio=rate[f"{ours} (mujoco)"] / rate[ours] if engine == "mujoco" else None,
    ppo_engine_ratio=(
      ppo[f"{ours} (mujoco)"] / ppo[ours] if engine == "mujoco" and args.ppo_iterations else None
    ),
  )


def _ppo_iterations(robot, args: BenchEnvArgs, device: str, engine: str):
  """Whole PPO iterations of stage 1 (rollout and update, `faststair train pretrain` as it is,
  with the default recipe): env steps per second of wall time, the median of every iteration
  but the first (which builds the graph of the networks' first update), and the mean
  iteration by phase (`TaskThroughput.ppo_iteration_ms`, from `IterationPhases`)."""
  import statistics
  import tempfile

  from faststair.rl.hooks import IterationPhases
  from faststair.rl.progress import PROGRESS_FILE, read_progress
  from faststair.rl.train import TrainPretrainArgs, train_stage
  from faststair.tasks.stages import PRETRAIN

  phases = IterationPhases()
  with tempfile.TemporaryDirectory(prefix="faststair-bench-") as tmp:
    train_stage(
      PRETRAIN,
      TrainPretrainArgs(
        num_envs=args.num_envs,
        iterations=args.ppo_iterations,
        save_interval=args.ppo_iterations,
        device=device,
        engine=engine,
        threads=args.threads,
        run_dir=Path(tmp),
        robot=robot.name,
        robot_description=args.robot_description if robot.name == args.robot else None,
      ),
      hooks=(phases,),
    )
    rows = read_progress(Path(tmp) / PRETRAIN.name / PROGRESS_FILE)
  return statistics.median(r.env_steps_per_s for r in rows[1:]), phases.mean_ms()


def bench_env(args: BenchEnvArgs) -> BenchEnvResult:
  from faststair.engines import check_threads, resolve_engine
  from faststair.rl.launch import resolve_device
  from faststair.robots import robot_spec

  if args.num_envs < 1 or args.steps < 1:
    raise FastStairInputError(
      f"--num-envs and --steps must be >= 1, got {args.num_envs}, {args.steps}"
    )
  if args.ppo_iterations < 0 or args.ppo_iterations == 1:
    raise FastStairInputError(
      f"--ppo-iterations must be 0 (skip) or at least 2 (the first is left out), got "
      f"{args.ppo_iterations}"
    )
  device = resolve_device(args.device)
  engine = resolve_engine(args.engine, device)
  threads = check_threads(args.threads)
  robot = robot_spec(args.robot, args.robot_description)
  own = _bench_robot(robot, args, device, engine)
  peer = None
  if engine == "mujoco" and args.envpool:
    from faststair.bench.peers import ENVPOOL_TASK, envpool_throughput

    print(f"[bench env] EnvPool {ENVPOOL_TASK}: {args.num_envs} envs ...", flush=True)
    peer = envpool_throughput(args.num_envs, threads, args.steps, args.warmup, args.actions)
    if peer is None:
      print("[bench env] EnvPool is not installed (pip install -e '.[peers]'): no anchor")
    else:
      print(
        f"[bench env] EnvPool {ENVPOOL_TASK}: {peer.env_steps_per_s:.0f} env-steps/s "
        f"({peer.ms_per_step:.2f} ms per step)",
        flush=True,
      )
  g1 = None
  if robot.name != "g1" and args.beside_g1:
    ref_run = _bench_robot(robot_spec("g1"), args, device, engine)
    ours, ref = (
      r.tasks[f"FastStair-Pretrain-{n.upper()}"].env_steps_per_s
      for r, n in ((own, robot.name), (ref_run, "g1"))
    )
    g1 = G1Throughput(
      tasks=ref_run.tasks,
      ratio=ref_run.ratio,
      engine_ratio=ref_run.engine_ratio,
      ppo_engine_ratio=ref_run.ppo_engine_ratio,
      faststair_throughput_vs_g1=ours / ref,
    )
    print(
      f"[bench env] FastStair task at N={args.num_envs}: {robot.name} {ours:.0f}, g1 {ref:.0f} "
      f"env-steps/s ({robot.name}/g1 {ours / ref:.3f})"
    )
  result = BenchEnvResult(
    device=device,
    num_envs=args.num_envs,
    robot=robot.name,
    engine=engine,
    threads=threads if engine == "mujoco" else None,
    tasks=own.tasks,
    ratio=own.ratio,
    engine_ratio=own.engine_ratio,
    ppo_engine_ratio=own.ppo_engine_ratio,
    g1=g1,
    actions=args.actions,
    envpool=peer,
    envpool_ratio=(
      own.tasks[f"FastStair-Pretrain-{robot.name.upper()} (mujoco)"].env_steps_per_s
      / peer.env_steps_per_s
      if peer is not None
      else None
    ),
  )
  if args.out is not None:
    result.write(args.out)
  if result.envpool_ratio is not None:
    print(
      f"ratio FastStair on mujoco ({threads} threads) / EnvPool {result.envpool.task}, "
      f"env-steps/s at N={args.num_envs}: {result.envpool_ratio:.2f}"
    )
  print(
    f"ratio FastStair/{robot.velocity_task_id} env-steps/s at N={args.num_envs}: {result.ratio:.3f}"
  )
  if result.engine_ratio is not None:
    print(
      f"ratio FastStair on mujoco ({threads} threads) / on mjlab, env-steps/s at "
      f"N={args.num_envs}: {result.engine_ratio:.2f}"
    )
  if result.ppo_engine_ratio is not None:
    print(
      f"ratio FastStair on mujoco ({threads} threads) / on mjlab, env-steps/s over whole PPO "
      f"iterations at N={args.num_envs}: {result.ppo_engine_ratio:.2f}"
    )
  return result
