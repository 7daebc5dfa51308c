"""`faststair eval terminations`: why a policy's training episodes end.

The other evaluations run the play task (no disturbances, no randomised terrain grid). This one
runs a checkpoint on the training env of its own stage (the terrain grid and its curriculum
levels, the command bands, the randomisation), once per disturbance scale
(`faststair.tasks.stairs_env_cfg.scale_disturbances`: 1 is the training's, 0 none), and counts
per terrain type how many robots ended an episode before the time-out, by which termination,
and when the first one ended. Robots are respawned by mjlab's own reset as in training, so a
robot that keeps falling on its tile counts every fall. It answers the question a short
``mean_episode_s`` in progress.csv raises: which part of the task ends the episodes.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

from faststair.engines import EngineOption, ThreadsOption
from faststair.tasks.stages import check_disturbance_scale
from faststair.utils.errors import FastStairInputError, InputFileNotFound, InputNotADirectory
from faststair.utils.fields import Fields, read_json, reading
from faststair.utils.io import write_json_atomic

RESULT_FILE = "terminations.json"


@dataclass(kw_only=True)
class EvalTerminationsArgs:
  """Why training episodes end: a checkpoint on its stage's training env, causes per terrain."""

  policy: Path
  """The checkpoint (``model_<it>.pt`` beside its contract.json)."""
  num_robots: int = 64
  duration: float = 8.0
  """Seconds per disturbance scale."""
  disturbance_scales: tuple[float, ...] = (1.0, 0.0)
  """One run per scale of the pushes' and impulses' magnitudes, in [0, 1]."""
  sampled: bool = False
  """Sample the actions from the policy's Gaussian, as training does (default: its mean)."""
  max_initial_level: int | None = None
  """Robots start on curriculum levels 0..this (None: the stage's own, 3); 0 puts them all on
  the easiest row, where a curriculum that demoted every robot has them."""
  device: str = "auto"
  engine: EngineOption = "auto"
  threads: ThreadsOption = None
  seed: int = 7
  out: Path = Path("eval_terminations")
  """Directory for terminations.json."""

  def run(self) -> TerminationsResult:
    return eval_terminations(self)


@dataclass(kw_only=True, frozen=True)
class TerrainCounts:
  """One terrain type's robots over one run."""

  robots: int
  ended_early: int
  """Robots whose episode ended before the time-out at least once."""
  causes: Mapping[str, int]
  """Episodes ended per termination term (a robot may end several)."""
  median_first_end_s: float | None
  """Median over `ended_early` robots of the time to their first early end [s]."""
  mean_initial_level: float
  """The curriculum level the robots started on (mean)."""

  @classmethod
  def from_json(cls, data: dict, path: str) -> TerrainCounts:
    f = Fields(data, path)
    causes = f.obj("causes")
    return cls(
      robots=f.integer("robots", minimum=1),
      ended_early=f.integer("ended_early", minimum=0),
      causes={k: causes.integer(k, minimum=0) for k in causes.keys()},
      median_first_end_s=f.number_or_none("median_first_end_s"),
      mean_initial_level=f.number("mean_initial_level"),
    )


@dataclass(kw_only=True, frozen=True)
class TerminationsRun:
  disturbance_scale: float
  by_terrain: Mapping[str, TerrainCounts]

  @classmethod
  def from_json(cls, data: dict, path: str) -> TerminationsRun:
    f = Fields(data, path)
    terrains = f.obj("by_terrain")
    return cls(
      disturbance_scale=f.number("disturbance_scale"),
      by_terrain={
        k: TerrainCounts.from_json(terrains.raw(k), terrains.name(k)) for k in terrains.keys()
      },
    )

  def ended_early_share(self) -> float:
    robots = sum(c.robots for c in self.by_terrain.values())
    return sum(c.ended_early for c in self.by_terrain.values()) / robots


@dataclass(kw_only=True, frozen=True)
class TerminationsResult:
  """``terminations.json``."""

  checkpoint: str
  stage: str
  robot: str
  engine: str
  num_robots: int
  duration_s: float
  sampled: bool
  max_initial_level: int | None
  seed: int
  runs: tuple[TerminationsRun, ...]

  def to_json(self) -> dict:
    return asdict(self)

  @classmethod
  def from_json(cls, data: dict, path: str = "") -> TerminationsResult:
    f = Fields(data, path)
    runs = f.elements("runs")
    return cls(
      checkpoint=f.text("checkpoint"),
      stage=f.text("stage"),
      robot=f.text("robot"),
      engine=f.text("engine"),
      num_robots=f.integer("num_robots", minimum=1),
      duration_s=f.number("duration_s"),
      sampled=f.flag("sampled"),
      max_initial_level=None
      if f.raw("max_initial_level") is None
      else f.integer("max_initial_level", minimum=0),
      seed=f.integer("seed"),
      runs=tuple(TerminationsRun.from_json(runs.raw(k), runs.name(k)) for k in runs.keys()),
    )

  @classmethod
  def read(cls, path: Path) -> TerminationsResult:
    with reading(path):
      return cls.from_json(read_json(path, "terminations result"))

  def lines(self) -> list[str]:
    """The result as a Markdown table."""
    out = [
      f"{self.checkpoint}: {self.num_robots} robots, {self.duration_s:g} s per scale, "
      f"{'sampled' if self.sampled else 'mean'} actions, engine {self.engine}",
      "",
      "| disturbances | terrain | robots | ended early | by cause | median first end [s] "
      "| initial level |",
      "|---|---|---|---|---|---|---|",
    ]
    for run in self.runs:
      for name, c in run.by_terrain.items():
        causes = ", ".join(f"{k} {v}" for k, v in c.causes.items() if v) or "none"
        first = "-" if c.median_first_end_s is None else f"{c.median_first_end_s:.2f}"
        out.append(
          f"| x{run.disturbance_scale:g} | {name} | {c.robots} | {c.ended_early} "
          f"({c.ended_early / c.robots:.0%}) | {causes} | {first} | {c.mean_initial_level:.1f} |"
        )
    return out


def _check(args: EvalTerminationsArgs) -> None:
  if not args.policy.is_file():
    raise InputFileNotFound(f"--policy {args.policy}: no such checkpoint")
  if args.num_robots < 1 or not args.duration > 0:
    raise FastStairInputError(
      f"--num-robots must be >= 1 and --duration > 0, got {args.num_robots}, {args.duration}"
    )
  if not args.disturbance_scales:
    raise FastStairInputError("give at least one --disturbance-scales value")
  for s in args.disturbance_scales:
    check_disturbance_scale(s, "--disturbance-scales")
  if args.max_initial_level is not None and args.max_initial_level < 0:
    raise FastStairInputError(f"--max-initial-level must be >= 0, got {args.max_initial_level}")
  if args.out.exists() and not args.out.is_dir():
    raise InputNotADirectory(f"--out {args.out} exists and is not a directory")


def eval_terminations(args: EvalTerminationsArgs) -> TerminationsResult:
  from faststair.engines import check_threads, resolve_engine
  from faststair.rl.contract import load_policy
  from faststair.rl.launch import resolve_device
  from faststair.robots import robot_spec

  _check(args)
  device = resolve_device(args.device)
  engine = resolve_engine(args.engine, device)
  check_threads(args.threads)
  actor, contract = load_policy(args.policy)
  actor.to(device)
  robot = robot_spec(contract.robot, contract.robot_description)
  runs = tuple(
    _run(args, robot, contract.spec, actor, scale, device, engine)
    for scale in args.disturbance_scales
  )
  result = TerminationsResult(
    checkpoint=str(args.policy),
    stage=contract.stage,
    robot=contract.robot,
    engine=engine,
    num_robots=args.num_robots,
    duration_s=args.duration,
    sampled=args.sampled,
    max_initial_level=args.max_initial_level,
    seed=args.seed,
    runs=runs,
  )
  args.out.mkdir(parents=True, exist_ok=True)
  write_json_atomic(args.out / RESULT_FILE, result.to_json())
  print("\n".join(result.lines()))
  print(f"[faststair eval terminations] wrote {args.out / RESULT_FILE}")
  return result


def terrain_names(env) -> list[str]:
  """Per env, the name of its terrain type: mjlab's sub-terrain name where the grid has one
  column per sub-terrain (its curriculum mode, as mjlab's own level logging assumes), else the
  column."""
  terrain = env.scene.terrain
  names = list(env.cfg.scene.terrain.terrain_generator.sub_terrains)
  types = terrain.terrain_types.tolist()
  if terrain.terrain_origins is not None and terrain.terrain_origins.shape[1] == len(names):
    return [names[t] for t in types]
  return [f"column {t}" for t in types]


def _run(args, robot, spec, actor, scale: float, device: str, engine: str) -> TerminationsRun:
  import torch
  from tensordict import TensorDict

  from faststair.engines import make_env
  from faststair.tasks.stairs_env_cfg import scale_disturbances, stairs_env_cfg

  cfg = scale_disturbances(stairs_env_cfg(robot, spec), scale)
  cfg.scene.num_envs = args.num_robots
  cfg.seed = args.seed
  if args.max_initial_level is not None:
    cfg.scene.terrain.max_init_terrain_level = args.max_initial_level
  env = make_env(cfg, device, engine=engine, threads=args.threads)
  try:
    obs, _ = env.reset()
    n = env.num_envs
    names = terrain_names(env)
    levels = env.scene.terrain.terrain_levels.float().cpu()
    tm = env.termination_manager
    causes = [c for c in tm.active_terms if not tm.get_term_cfg(c).time_out]
    counts = torch.zeros(n, len(causes), dtype=torch.long, device=device)
    first_end = torch.full((n,), math.nan, device=device)
    torch.manual_seed(args.seed)
    steps = max(1, round(args.duration / env.step_dt))
    for k in range(steps):
      with torch.inference_mode():
        actions = actor(TensorDict(obs, batch_size=[n]), stochastic_output=args.sampled)
      obs, *_ = env.step(actions)
      # The step's terminations, read before the next step overwrites them (mjlab resets the
      # terminated envs inside `step`, after computing these).
      ended = torch.stack([tm.get_term(c).bool() for c in causes], 1)
      counts += ended.long()
      early = ended.any(1) & first_end.isnan()
      first_end[early] = (k + 1) * env.step_dt
  finally:
    env.close()
  counts, first_end = counts.cpu(), first_end.cpu()
  by_terrain: dict[str, TerrainCounts] = {}
  for name in dict.fromkeys(names):
    mask = torch.tensor([t == name for t in names])
    ends = [float(t) for t in first_end[mask] if not math.isnan(t)]
    by_terrain[name] = TerrainCounts(
      robots=int(mask.sum()),
      ended_early=len(ends),
      causes=dict(zip(causes, counts[mask].sum(0).tolist(), strict=True)),
      median_first_end_s=statistics.median(ends) if ends else None,
      mean_initial_level=float(levels[mask].mean()),
    )
  return TerminationsRun(disturbance_scale=scale, by_terrain=by_terrain)
