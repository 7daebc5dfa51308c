"""`faststair bench walk`: the walking protocol's walk score of training runs, checkpoint by
checkpoint, at equal env steps (docs/learning.md).

Each arm is a stage directory of a training run (``--arm NAME=RUN_DIR/pretrain``). Every
``--every``-th checkpoint of it is evaluated deterministically (the actor's mean action, no
observation noise, pushes or randomisation: the play task) on flat ground, `--robots` robots
per speed, under fixed forward commands of 0.3, 0.6 and 0.9 m/s for `--duration` s:

- distance ratio: the distance each robot's base progressed along its starting heading
  (its displacement projected on that heading, as it stood before any fall) over the distance
  commanded (v T), capped at 1 (a robot that overshoots does not make up for one that stands;
  one that circles or sways in place earns nothing); its mean over the robots and the speeds
  is the **walk score**;
- falls: the fraction of robots whose episode terminated (the task's fall tests);
- single support: the fraction of control steps, before a fall, with exactly one sole in
  contact (a robot that stands scores 0, a walking gait about 0.5-0.8);
- and, to tell why a score is low: the base's forward speed in its own frame (a robot that
  steps short moves slowly even on its heading), the heading drift (|yaw change| since the
  start, at the fall or the end: a robot that turns away progresses less than it moves; its
  signed mean tells a turn all robots share from each one's own wander) and
  the touchdowns per second (both soles; the gait clock asks for 2 f = 2-3 steps/s, a shuffle
  or a chattering contact makes more).

An arm **walks** at the first checkpoint with a walk score >= 0.8 and <= 10 % falls; the JSON
reports that checkpoint's env steps, or that the arm did not walk within its run.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from faststair.engines import EngineOption, ThreadsOption
from faststair.rl.checkpoints import Checkpoint, list_checkpoints
from faststair.tasks.names import ACTOR_GROUP, FEET_CONTACT, TWIST_COMMAND
from faststair.utils.errors import FastStairInputError

WALK_SPEEDS = (0.3, 0.6, 0.9)
"""The protocol's forward commands [m/s]."""
WALK_SCORE_GOAL = 0.8
"""A walk score at or above this, with at most `WALK_FALLS_MAX` falls, is walking."""
WALK_FALLS_MAX = 0.10


@dataclass(kw_only=True, frozen=True)
class SpeedScore:
  """One checkpoint at one commanded speed, over its robots."""

  speed: float
  distance_ratio: float
  falls: float
  single_support: float
  forward_speed: float = math.nan
  """Mean forward velocity of the base in its own frame over the steps lived [m/s]
  (NaN: a result from before it was measured, as the three below)."""
  heading_drift: float = math.nan
  """Mean |yaw change| from the start to the fall or the end [rad]."""
  heading_turn: float = math.nan
  """Mean signed yaw change over the same span [rad], + counter-clockwise (to the left): near
  +-`heading_drift` when the robots all turn one way (a lopsided gait), near 0 when each
  wanders its own way."""
  touchdowns_per_s: float = math.nan
  """Mean sole touchdowns (both soles) per second lived."""


_DIAGNOSTICS = ("forward_speed", "heading_drift", "heading_turn", "touchdowns_per_s")
"""`SpeedScore`'s fields that results written before them lack."""


@dataclass(kw_only=True, frozen=True)
class CheckpointScore:
  """The walk score of one checkpoint."""

  iteration: int
  env_steps: int
  walk_score: float
  """Mean distance ratio over the robots and speeds."""
  falls: float
  """Mean fall fraction over the speeds."""
  single_support: float
  speeds: tuple[SpeedScore, ...]

  @property
  def walks(self) -> bool:
    return self.walk_score >= WALK_SCORE_GOAL and self.falls <= WALK_FALLS_MAX

  def diagnostics(self) -> str:
    """The per-speed diagnostics as one phrase: ``at 0.3/0.6/0.9 m/s: forward
    0.09/0.21/0.36 m/s, heading drift 0.53/0.49/1.20 rad (signed +0.10/-0.42/+1.18),
    touchdowns 4.8/3.9/3.4 per s``."""

    def row(key: str, fmt: str) -> str:
      return "/".join(format(getattr(s, key), fmt) for s in self.speeds)

    return (
      f"at {row('speed', '.1f')} m/s: forward {row('forward_speed', '.2f')} m/s, heading "
      f"drift {row('heading_drift', '.2f')} rad (signed {row('heading_turn', '+.2f')}), "
      f"touchdowns {row('touchdowns_per_s', '.1f')} per s"
    )


@dataclass(kw_only=True, frozen=True)
class ArmScores:
  """One arm's checkpoints, in training order."""

  name: str
  stage_dir: str
  checkpoints: tuple[CheckpointScore, ...]

  @property
  def first_walk_env_steps(self) -> int | None:
    """Env steps of the first checkpoint that walks (None: none did)."""
    return next((c.env_steps for c in self.checkpoints if c.walks), None)


@dataclass(kw_only=True, frozen=True)
class WalkResult:
  """`faststair bench walk`'s JSON (``--out``)."""

  speeds: tuple[float, ...]
  robots_per_speed: int
  duration_s: float
  engine: str
  arms: tuple[ArmScores, ...]

  def to_json(self) -> dict:
    out = asdict(self)
    for arm, data in zip(self.arms, out["arms"], strict=True):
      data["first_walk_env_steps"] = arm.first_walk_env_steps
      for c, d in zip(arm.checkpoints, data["checkpoints"], strict=True):
        d["walks"] = c.walks
    return out

  @classmethod
  def from_json(cls, data: object, path: str = "walk") -> WalkResult:
    """The result `to_json` wrote (its derived fields, ``walks`` and ``first_walk_env_steps``,
    are recomputed, not read)."""
    from faststair.utils.fields import Fields

    f = Fields(data, path)

    def checkpoint(c: Fields) -> CheckpointScore:
      speeds = c.elements("speeds")
      return CheckpointScore(
        iteration=c.integer("iteration", minimum=0),
        env_steps=c.integer("env_steps", minimum=0),
        walk_score=c.number("walk_score"),
        falls=c.number("falls"),
        single_support=c.number("single_support"),
        speeds=tuple(
          SpeedScore(
            speed=s.number("speed"),
            distance_ratio=s.number("distance_ratio"),
            falls=s.number("falls"),
            single_support=s.number("single_support"),
            **{k: s.number(k) for k in _DIAGNOSTICS if k in s},
          )
          for s in (speeds.obj(k) for k in speeds.keys())
        ),
      )

    arms = f.elements("arms")
    return cls(
      speeds=f.numbers("speeds"),
      robots_per_speed=f.integer("robots_per_speed", minimum=1),
      duration_s=f.number("duration_s"),
      engine=f.choice("engine", ("mjlab", "mujoco")),
      arms=tuple(
        ArmScores(
          name=a.text("name"),
          stage_dir=a.text("stage_dir"),
          checkpoints=tuple(
            checkpoint(cs.obj(k)) for cs in (a.elements("checkpoints"),) for k in cs.keys()
          ),
        )
        for a in (arms.obj(k) for k in arms.keys())
      ),
    )

  @classmethod
  def read(cls, path: Path) -> WalkResult:
    from faststair.utils.fields import read_json, reading

    data = read_json(path, "walk result")
    with reading(path):
      return cls.from_json(data, str(path))


@dataclass(kw_only=True)
class BenchWalkArgs:
  """The walking protocol's walk score of training runs, checkpoint by checkpoint."""

  arm: list[str] = field(default_factory=list)
  """Arms to score: NAME=STAGE_DIR [NAME=STAGE_DIR ...] (a training run's stage directory,
  e.g. runs/walk/control/pretrain)."""
  every: int = 1
  """Score every k-th checkpoint of each arm (its last one always)."""
  robots: int = 16
  """Robots per commanded speed."""
  duration: float = 10.0
  """Seconds each robot walks [s]."""
  engine: EngineOption = "auto"
  threads: ThreadsOption = None
  seed: int = 0
  out: Path = Path("walk.json")
  """Where the JSON goes; a figure of the curves goes beside it (same name, .png)."""

  def run(self) -> WalkResult:
    return bench_walk(self)


def _arms(specs: list[str]) -> dict[str, Path]:
  if not specs:
    raise FastStairInputError("give at least one --arm NAME=STAGE_DIR")
  arms: dict[str, Path] = {}
  for spec in specs:
    name, sep, path = spec.partition("=")
    if not sep or not name or not path:
      raise FastStairInputError(f"--arm must be NAME=STAGE_DIR, got {spec!r}")
    if name in arms:
      raise FastStairInputError(f"--arm {name!r} is given twice")
    if not Path(path).is_dir():
      raise FastStairInputError(f"--arm {name}: {path} is not a directory")
    arms[name] = Path(path)
  return arms


def check_walk_args(args: BenchWalkArgs) -> dict[str, Path]:
  """The arms, after every option is checked (before any env is built)."""
  from faststair.engines import check_threads, resolve_engine

  if args.every < 1 or args.robots < 1:
    raise FastStairInputError(
      f"--every and --robots must be >= 1, got {args.every} and {args.robots}"
    )
  if not args.duration > 0:
    raise FastStairInputError(f"--duration must be > 0, got {args.duration}")
  resolve_engine(args.engine, "cpu")
  check_threads(args.threads)
  return _arms(args.arm)


def _selected(stage_dir: Path, every: int) -> list[Checkpoint]:
  found = list_checkpoints(stage_dir)[::-1]  # oldest first
  if not found:
    raise FastStairInputError(f"{stage_dir} holds no model_<N>.pt checkpoint")
  picked = found[::every]
  if picked[-1] != found[-1]:
    picked.append(found[-1])
  return picked


def _env_steps(stage_dir: Path) -> dict[int, int]:
  """Iteration -> cumulative env steps after it, from the run's progress.csv."""
  from faststair.rl.progress import read_progress

  path = stage_dir / "progress.csv"
  if not path.is_file():
    raise FastStairInputError(f"{stage_dir} has no progress.csv")
  return {row.iteration: row.env_steps for row in read_progress(path)}


def walk_env_cfg(robot, spec, robots: int, duration: float, seed: int):
  """The play task of the stage `spec` (a `StageSpec`) on flat ground, `robots` robots per
  protocol speed, each env's forward command fixed by its index (speed k for envs
  [k R, (k + 1) R))."""
  import torch

  from faststair.tasks.mdp.twist_command import ScriptedTwistCommandCfg
  from faststair.tasks.stairs_env_cfg import fixed_forward_command, flat_ground, stairs_env_cfg

  cfg = stairs_env_cfg(robot, spec, play=True)
  cfg.scene.num_envs = robots * len(WALK_SPEEDS)
  cfg.seed = seed
  cfg.episode_length_s = duration + 1.0  # no time-out inside the walk
  flat_ground(cfg, size=(48.0, 48.0))
  fixed_forward_command(cfg, 0.0)
  speeds = torch.tensor(WALK_SPEEDS).repeat_interleave(robots)

  def profile(env) -> torch.Tensor:
    twist = torch.zeros(env.num_envs, 3, device=env.device)
    twist[:, 0] = speeds.to(env.device)
    return twist

  twist = cfg.commands[TWIST_COMMAND]
  cfg.commands[TWIST_COMMAND] = ScriptedTwistCommandCfg(
    entity_name=twist.entity_name,
    resampling_time_range=(1e9, 1e9),
    ranges=twist.ranges,
    profile=profile,
  )
  return cfg


def speed_score(
  speed,
  duration,
  distance,
  fell,
  single,
  lived,
  *,
  dt=None,
  forward=None,
  turn=None,
  touchdowns=None,
) -> SpeedScore:
  """One speed's scores from its robots' ``[R]`` tensors: forward distance [m] before a fall,
  fell (bool), single-support steps and steps lived before a fall; and, for the diagnostics
  (None: NaN), the sum over the steps lived of the base's forward velocity in its own frame
  [m/s], the signed yaw change at the fall or the end [rad] (wrapped to [-pi, pi)) and the
  touchdowns, at control step `dt` [s]."""
  ratio = (distance / (speed * duration)).clamp(0.0, 1.0)
  steps = lived.clamp_min(1)

  def mean(x):
    return math.nan if x is None else float(x.mean())

  return SpeedScore(
    speed=speed,
    distance_ratio=float(ratio.mean()),
    falls=float(fell.float().mean()),
    single_support=float((single / steps).mean()),
    forward_speed=mean(None if forward is None else forward / steps),
    heading_drift=mean(None if turn is None else turn.abs()),
    heading_turn=mean(turn),
    touchdowns_per_s=mean(None if touchdowns is None or dt is None else touchdowns / (steps * dt)),
  )


def score_checkpoint(
  checkpoint: Path, args: BenchWalkArgs, iteration: int, env_steps: int
) -> CheckpointScore:
  """Walk `checkpoint`'s actor (its mean action) `args.duration` s at each protocol speed."""
  import torch
  from tensordict import TensorDict

  from faststair.engines import make_env
  from faststair.rl.contract import load_policy
  from faststair.robots import robot_spec

  actor, contract = load_policy(checkpoint)
  robot = robot_spec(contract.robot, contract.robot_description)
  cfg = walk_env_cfg(robot, contract.spec, args.robots, args.duration, args.seed)
  env = make_env(cfg, "cpu", engine=args.engine, threads=args.threads)
  try:
    obs, _ = env.reset()
    n, dt = env.num_envs, env.step_dt
    base = env.scene["robot"].data
    start_xy = base.root_link_pos_w[:, :2].clone()
    heading = torch.stack((torch.cos(base.heading_w), torch.sin(base.heading_w)), dim=1)
    contact = env.scene[FEET_CONTACT]
    alive = torch.ones(n, dtype=torch.bool)
    fell = torch.zeros(n, dtype=torch.bool)
    distance = torch.zeros(n)
    single = torch.zeros(n)
    lived = torch.zeros(n)
    forward = torch.zeros(n)
    turn = torch.zeros(n)
    touchdowns = torch.zeros(n)
    yaw0 = base.heading_w.clone()
    was_down = contact.data.found > 0  # [n, 2]: each sole's contact after the previous step
    # A sole's first contact is not a step: the reset spawns the robot 1-5 cm above the ground.
    landed = was_down.clone()
    steps = int(round(args.duration / dt))
    with torch.inference_mode():
      for _ in range(steps):
        actions = actor(TensorDict({ACTOR_GROUP: obs[ACTOR_GROUP]}, batch_size=[n]))
        obs, _, terminated, truncated, _ = env.step(actions)
        ended = terminated | truncated
        fell |= alive & terminated
        alive &= ~ended
        # Progress along the starting heading; a robot whose episode ended keeps what it had
        # (after the step its base is already the reset's).
        progress = ((base.root_link_pos_w[:, :2] - start_xy) * heading).sum(dim=1)
        distance = torch.where(alive, progress, distance)
        turned = torch.remainder(base.heading_w - yaw0 + math.pi, 2 * math.pi) - math.pi
        turn = torch.where(alive, turned, turn)
        forward += torch.where(alive, base.root_link_lin_vel_b[:, 0], 0.0)
        is_down = contact.data.found > 0  # [n, 2]
        step = is_down & ~was_down & landed
        touchdowns += torch.where(alive, step.sum(dim=1), 0).float()
        landed |= is_down
        was_down = is_down.clone()
        single += (alive & (is_down.sum(dim=1) == 1)).float()
        lived += alive.float()
  finally:
    env.close()

  def at(x, k):
    return x[k * args.robots : (k + 1) * args.robots]

  per_speed = [
    speed_score(
      speed,
      args.duration,
      at(distance, k),
      at(fell, k),
      at(single, k),
      at(lived, k),
      dt=dt,
      forward=at(forward, k),
      turn=at(turn, k),
      touchdowns=at(touchdowns, k),
    )
    for k, speed in enumerate(WALK_SPEEDS)
  ]
  return CheckpointScore(
    iteration=iteration,
    env_steps=env_steps,
    walk_score=sum(s.distance_ratio for s in per_speed) / len(per_speed),
    falls=sum(s.falls for s in per_speed) / len(per_speed),
    single_support=sum(s.single_support for s in per_speed) / len(per_speed),
    speeds=tuple(per_speed),
  )


def bench_walk(args: BenchWalkArgs) -> WalkResult:
  from faststair.engines import resolve_engine
  from faststair.utils.io import write_json_atomic

  arms = check_walk_args(args)
  plans = {name: (_selected(d, args.every), _env_steps(d)) for name, d in arms.items()}
  for name, (picked, steps) in plans.items():
    missing = [c.iteration for c in picked if c.iteration not in steps]
    if missing:
      raise FastStairInputError(
        f"--arm {name}: progress.csv has no row for checkpoint iteration {missing[0]}"
      )
  scored = []
  for name, stage_dir in arms.items():
    picked, steps = plans[name]
    scores = []
    for checkpoint in picked:
      iteration = checkpoint.iteration
      score = score_checkpoint(checkpoint.path, args, iteration, steps[iteration])
      print(
        f"[faststair] walk {name} it {iteration} ({score.env_steps:,} env steps): score "
        f"{score.walk_score:.2f}, falls {score.falls:.0%}, single support "
        f"{score.single_support:.0%}; {score.diagnostics()}",
        flush=True,
      )
      scores.append(score)
    scored.append(ArmScores(name=name, stage_dir=str(stage_dir), checkpoints=tuple(scores)))
  result = WalkResult(
    speeds=WALK_SPEEDS,
    robots_per_speed=args.robots,
    duration_s=args.duration,
    engine=resolve_engine(args.engine, "cpu"),
    arms=tuple(scored),
  )
  args.out.parent.mkdir(parents=True, exist_ok=True)
  write_json_atomic(args.out, result.to_json())
  plot_walk(result, args.out.with_suffix(".png"))
  return result


def plot_walk(result: WalkResult, path: Path) -> None:
  """Walk score, falls and single support against env steps, one line per arm."""
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
  for arm in result.arms:
    x = [c.env_steps / 1e6 for c in arm.checkpoints]
    for ax, key in zip(axes, ("walk_score", "falls", "single_support"), strict=True):
      ax.plot(x, [getattr(c, key) for c in arm.checkpoints], marker="o", label=arm.name)
  for ax, title in zip(axes, ("walk score", "falls", "single support"), strict=True):
    ax.set_title(title)
    ax.set_xlabel("env steps [M]")
    ax.grid(alpha=0.3)
  axes[0].axhline(WALK_SCORE_GOAL, color="k", lw=0.8, ls="--")
  axes[1].axhline(WALK_FALLS_MAX, color="k", lw=0.8, ls="--")
  axes[0].legend()
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  plt.close(fig)
