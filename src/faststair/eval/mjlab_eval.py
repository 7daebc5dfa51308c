"""`faststair eval success|velocity|foothold`: the paper's simulation experiments (Sec. IV-D, E).

All three run the task on either engine (``--engine``: mjlab, the training simulator, or MuJoCo
C) on one pyramid staircase, with N robots started near its centre with random headings,
observation noise, pushes and curriculum off. A policy is any FastStair checkpoint; several
(``--policy name=CKPT``) are compared side by side; each is recorded with its engine.

- success: commanded forward speed v in {0.5, 1.0, 1.5, 2.0} m/s; a robot succeeds when it
  reaches the staircase's far edge (its base leaves the square the flights span) within the
  episode without falling. ``--direction up`` (default) starts in the pit of an inverted
  pyramid, so every heading climbs; ``down`` starts on top of a pyramid. Besides the ratios,
  the median reach: how far from the centre the robots' bases got (`update_reach`), which
  says where a policy that does not cross stops.
- velocity: the forward command is resampled uniformly in [-0.3, 1.6] m/s every 3 s; per
  robot, the mean absolute error between commanded and measured forward velocity (yaw frame)
  until it falls or the episode ends.
- foothold: at v in {0.4, 0.6, 0.8, 1.0} m/s, the mean planar distance between the planner's
  target for a swing and the sole's position when that foot touches down, late landings (after
  the clock has switched feet) included (`update_touchdowns`).

``--video-dir DIR`` adds a clip per policy and condition, ``DIR/<policy>_<condition>.mp4``: the
first ``--video-seconds`` of the rollout, robot 0 seen by mjlab's offscreen renderer from a
camera that follows it, with the command terms' debug visuals (`rollout`'s `video`).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from faststair.engines import EngineOption, ThreadsOption
from faststair.eval import staircase
from faststair.robots.spec import RobotDescription
from faststair.tasks.names import (
  ACTOR_GROUP,
  FEET_CONTACT,
  FOOTHOLD_COMMAND,
  RESET_BASE,
  TWIST_COMMAND,
)
from faststair.utils.errors import FastStairInputError, InputFileNotFound

if TYPE_CHECKING:  # numpy and torch are imported where they run: `--help` must not wait for them
  import numpy as np
  import torch
  from mjlab.envs import ManagerBasedRlEnv

  from faststair.eval.results import EvalResults
  from faststair.rl.contract import PolicyContract

SUCCESS_SPEEDS = (0.5, 1.0, 1.5, 2.0)
FOOTHOLD_SPEEDS = (0.4, 0.6, 0.8, 1.0)


def parse_policies(specs: list[str]) -> dict[str, Path]:
  """``["fast=runs/a/lora/model_9.pt", "runs/b/pretrain/model_3.pt"]`` -> {name: path}."""
  out: dict[str, Path] = {}
  for spec in specs:
    name, _, path = spec.rpartition("=")
    path_ = Path(path)
    name = name or path_.parent.name
    if not path_.is_file():
      raise InputFileNotFound(f"--policy {spec}: checkpoint not found: {path_}")
    if name in out:
      raise FastStairInputError(f"--policy {spec}: the name {name!r} is given twice")
    out[name] = path_
  if not out:
    raise FastStairInputError("give at least one --policy NAME=CKPT")
  return out


@dataclass(kw_only=True)
class EvalArgs:
  """Options shared by the evaluations."""

  policy: list[str] = field(default_factory=list)
  """Policies to evaluate, side by side: --policy NAME=CKPT [NAME=CKPT ...] (a bare CKPT is
  named after its stage directory)."""
  num_robots: int = 500
  """Robots per condition (the paper: 500)."""
  duration: float = 20.0
  """Episode length [s]."""
  step_height: float = 0.25
  """Stair rise [m] (the paper: 25 cm; for the shorter G1 also try 0.20)."""
  tread: float = 0.30
  """Stair tread [m]."""
  out: Path = Path("eval")
  """Directory for results.json and the figure."""
  perception: Literal["ground-truth", "camera", "both"] = "ground-truth"
  """The actor's map: the ray-cast truth, the simulated head camera (D435i model + fusion),
  or both side by side (camera runs are named "<policy> (camera)")."""
  device: str = "auto"
  engine: EngineOption = "auto"
  threads: ThreadsOption = None
  robot: str = "g1"
  """Robot: g1 (mjlab's Unitree G1) or oli (LimX Oli, from --robot-description)."""
  robot_description: RobotDescription = None
  seed: int = 0
  video_dir: Path | None = None
  """Also write a clip per policy and condition into this directory
  (created): DIR/<policy>_<condition>.mp4, the first --video-seconds of
  robot 0, offscreen (EGL or OSMesa; see the README)."""
  video_seconds: float = 5.0
  """Length of each --video-dir clip [s] (at most --duration)."""
  video_width: int = 640
  """Width of --video-dir's frames [pixels, a multiple of 16]."""
  video_height: int = 480
  """Height of --video-dir's frames [pixels, a multiple of 16]."""


@dataclass(kw_only=True)
class EvalSuccessArgs(EvalArgs):
  """Traversal success ratio on pyramid stairs at 0.5/1.0/1.5/2.0 m/s (paper Fig. 9)."""

  speeds: tuple[float, ...] = SUCCESS_SPEEDS
  direction: Literal["up", "down"] = "up"
  """up: start in an inverted pyramid's pit and climb out; down: start on a pyramid's top."""

  def run(self) -> EvalResults:
    return run_eval("success", self)


@dataclass(kw_only=True)
class EvalVelocityArgs(EvalArgs):
  """Velocity-tracking MAE with v_x resampled in [-0.3, 1.6] m/s every 3 s (paper Fig. 10)."""

  resample_s: float = 3.0
  vx_range: tuple[float, float] = (-0.3, 1.6)
  terrain: Literal["stairs", "flat"] = "stairs"
  """stairs: the --step-height/--tread staircase (paper Fig. 10); flat: flat ground, a
  48 m patch so a robot keeps walking for the whole --duration (training milestone M1:
  docs/learning.md)."""

  def run(self) -> EvalResults:
    return run_eval("velocity", self)


@dataclass(kw_only=True)
class EvalFootholdArgs(EvalArgs):
  """Planned vs executed foothold distance at 0.4/0.6/0.8/1.0 m/s (paper Fig. 7)."""

  speeds: tuple[float, ...] = FOOTHOLD_SPEEDS

  def run(self) -> EvalResults:
    return run_eval("foothold", self)


def eval_env_cfg(
  args: EvalArgs,
  contract: PolicyContract,
  *,
  up: bool,
  vx: tuple[float, float],
  resample_s: float,
  camera: bool = False,
  terrain: Literal["stairs", "flat"] = "stairs",
):
  """The play task of the checkpoint's stage on one staircase (or flat ground), N robots at
  its centre."""
  from faststair.robots import robot_spec
  from faststair.tasks.stairs_env_cfg import (
    fixed_forward_command,
    flat_ground,
    single_staircase,
    stairs_env_cfg,
  )

  if contract.robot != args.robot:
    raise FastStairInputError(
      f"the policy was trained for {contract.robot!r}, --robot is {args.robot!r}"
    )
  robot = robot_spec(args.robot, args.robot_description or contract.robot_description)
  contract.require(f"the {contract.stage} checkpoint", control_dt=robot.control_dt)
  cfg = stairs_env_cfg(robot, contract.spec, play=True)
  cfg.scene.num_envs = args.num_robots
  cfg.seed = args.seed
  cfg.episode_length_s = args.duration
  size, border = (staircase.SIZE_M, staircase.SIZE_M), staircase.BORDER_M
  if terrain == "flat":
    size = (48.0, 48.0)
    flat_ground(cfg, size=size)
  else:
    single_staircase(
      cfg,
      rise=args.step_height,
      up=up,
      tread=args.tread,
      platform_width=staircase.PLATFORM_WIDTH_M,
      border_width=border,
      size=size,
    )
  cfg.events[RESET_BASE].params["pose_range"].update(x=(-0.5, 0.5), y=(-0.5, 0.5))
  fixed_forward_command(cfg, vx, resample_s)
  if camera:
    from faststair.tasks.stairs_env_cfg import use_camera_perception

    use_camera_perception(cfg, robot)
  # The flights span the square |x|, |y| < size/2 - border around the centre.
  edge = size[0] / 2 - border
  return cfg, edge


def rollout(
  args: EvalArgs,
  checkpoint: Path,
  *,
  up: bool = True,
  vx: tuple[float, float],
  resample_s: float = 1e9,
  camera: bool = False,
  act: Callable[[ManagerBasedRlEnv, dict], torch.Tensor] | None = None,
  video: Path | None = None,
  terrain: Literal["stairs", "flat"] = "stairs",
) -> dict[str, np.ndarray]:
  """Run one condition; per robot: outcome, reach, velocity MAE, foothold errors; and the
  engine that stepped it.

  `act(env, obs) -> actions`, if given, replaces the checkpoint's actor (whose stage and robot
  still build the task): called once per control step before ``env.step``, it may also write
  the simulation's state (a scripted robot, for tests). None: the actor acts.

  `video`: an MP4 of the first ``args.video_seconds`` (camera:
  `faststair.tasks.env.offscreen_video_cfg`); only then is the env built with mjlab's
  offscreen renderer. Its frames are rendered before the steps that start a frame period, at
  the nearest whole division of the control rate to 30 fps.
  """
  from faststair.engines import make_env
  from faststair.rl.contract import load_policy
  from faststair.rl.launch import resolve_device
  from faststair.tasks.env import offscreen_video_cfg

  device = resolve_device(args.device)
  actor, contract = load_policy(checkpoint)
  actor.to(device)
  cfg, edge = eval_env_cfg(
    args, contract, up=up, vx=vx, resample_s=resample_s, camera=camera, terrain=terrain
  )
  if video is not None:
    offscreen_video_cfg(cfg, args.video_width, args.video_height)
  # The camera-perception variant casts its depth rays on MuJoCo Warp (mjlab) only.
  engine = "mjlab" if camera and args.engine == "auto" else args.engine
  env = make_env(
    cfg,
    device,
    engine=engine,
    threads=args.threads,
    render_mode=None if video is None else "rgb_array",
  )
  try:
    return _rollout(env, device, args, actor, act, edge, video)
  finally:
    env.close()


def _rollout(env, device, args, actor, act, edge, video) -> dict[str, np.ndarray]:
  """`rollout`'s loop on its built env."""
  import numpy as np
  import torch
  from tensordict import TensorDict

  from faststair.engines import engine_of
  from faststair.utils.video import Mp4Writer
  from faststair.utils.video_options import frame_stride

  obs, _ = env.reset()
  robot = env.scene["robot"]
  engine = engine_of(env)
  twist = env.command_manager.get_term(TWIST_COMMAND)
  foothold = env.command_manager.get_term(FOOTHOLD_COMMAND)
  contact = env.scene[FEET_CONTACT]
  n = env.num_envs
  origin = env.scene.env_origins[:, :2].clone()
  # from where each robot starts, so one that falls in its first step has its spawn's reach
  reach = (robot.data.root_link_pos_w[:, :2] - origin).abs().max(dim=1).values
  alive = torch.ones(n, dtype=torch.bool, device=device)  # first episode still running
  success = torch.zeros(n, dtype=torch.bool, device=device)
  fell = torch.zeros(n, dtype=torch.bool, device=device)
  abs_err = torch.zeros(n, device=device)
  count = torch.zeros(n, device=device)
  was_down = contact.data.found.bool().clone()
  foot_err: list[torch.Tensor] = []
  late = torch.zeros((), dtype=torch.long, device=device)
  planned = torch.full((n, 2, 2), torch.nan, device=device)
  steps = int(round(args.duration / env.step_dt))
  stride = frame_stride(env.step_dt)
  video_steps = min(steps, int(round(args.video_seconds / env.step_dt)))
  writer = None if video is None else Mp4Writer(video, 1.0 / (stride * env.step_dt))
  # An error or an interrupt leaves no clip, not half of one.
  try:
    with torch.inference_mode():
      for step in range(steps):
        if writer is not None and step == video_steps:
          writer.close()
          writer = None
        if writer is not None and step % stride == 0:
          writer.append(env.render())
        # The swing in effect during this step: its foot and its (re-planned) target.
        target, swing_left = foothold.target_w[:, :2].clone(), foothold.swing_left.clone()
        if act is None:
          actions = actor(TensorDict({ACTOR_GROUP: obs[ACTOR_GROUP]}, batch_size=[n]))
        else:
          actions = act(env, obs)
        obs, _, terminated, truncated, _ = env.step(actions)
        # Forward velocity error while the first episode runs (yaw frame ~ base frame here).
        err = (twist.command[:, 0] - robot.data.root_link_lin_vel_b[:, 0]).abs()
        abs_err += torch.where(alive, err, torch.zeros_like(err))
        count += alive.float()
        # Touchdowns of either foot against the target of that foot's own swing. A robot that
        # ended its episode in this step is already reset: its feet are the new episode's.
        down = contact.data.found.bool()
        planned, td_err, td_late = update_touchdowns(
          planned,
          target,
          swing_left,
          was_down,
          down,
          foothold.feet_w()[:, :, :2],
          alive & ~(terminated | truncated),
        )
        foot_err.append(td_err[~td_err.isnan()])
        late += td_late.sum()
        was_down = down.clone()
        # The base's distance from the staircase's centre, max(|x|, |y|): the flights are
        # concentric squares, so it measures the way up (or down) whatever the heading.
        away = (robot.data.root_link_pos_w[:, :2] - origin).abs().max(dim=1).values
        reach = update_reach(reach, away, alive & ~(terminated | truncated))
        alive, success, fell = update_outcome(
          alive, success, fell, away >= edge, terminated, truncated
        )
    if writer is not None:  # the clip spans the whole rollout
      writer.close()
  except BaseException:
    if writer is not None:
      writer.abort()
    raise
  return {
    "success": success.cpu().numpy(),
    "fell": fell.cpu().numpy(),
    "reach_m": reach.cpu().numpy(),
    "engine": engine,
    "velocity_mae": (abs_err / count.clamp_min(1)).cpu().numpy(),
    "foothold_error": torch.cat(foot_err).cpu().numpy() if foot_err else np.zeros(0),
    "late_touchdowns": int(late),
    "video": None if video is None else str(video),
  }


def touchdowns(was_down, down):
  """Contact onsets ``[N, 2]`` bool per robot and foot (left, right): in contact after the step
  and not before it, ``down & ~was_down``."""
  return down & ~was_down


def latch_swing_targets(planned, target, swing_left):
  """`planned` ``[N, 2, 2]`` (per foot, the planar target of its current or last swing) with
  the swinging foot's entry set to this step's `target` ``[N, 2]`` (`swing_left` ``[N]``)."""
  import torch

  swing = torch.stack((swing_left, ~swing_left), dim=1)
  return torch.where(swing[..., None], target[:, None, :], planned)


def update_touchdowns(planned, target, swing_left, was_down, down, feet, count):
  """One step of the foothold bookkeeping, per robot and foot (left, right).

  Args:
    planned: ``[N, 2, 2]`` per foot, the planar target of its current or last swing (NaN
      before its first swing).
    target, swing_left: ``[N, 2]``, ``[N]`` the command's target and swing foot in effect
      during this step (read before ``env.step``).
    was_down, down: ``[N, 2]`` bool, foot contact before and after the step.
    feet: ``[N, 2, 2]`` planar sole positions after the step.
    count: ``[N]`` bool, robots whose touchdowns count in this step.

  Returns ``(planned, error, late)``: the updated targets; ``[N, 2]`` the planar distance
  ||p_sole - u_T|| of each foot that touched down in this step (contact onset), NaN where none
  counted; ``[N, 2]`` bool, those touchdowns that came after the clock had switched to the
  other foot.

  The swing foot's target is latched every step, so once the clock switches feet it holds
  the last target planned for that swing (the planner re-plans u_T every step). Every
  touchdown of a foot is compared with that latched target, whenever it happens: a late
  landing, made after its swing time ran out, is the large error the metric must not drop.
  A foot has no target before its first swing of the episode (the stance foot at a reset),
  nor after its landing was counted once the swing has ended (one touchdown per swing).
  """
  import torch

  swing = torch.stack((swing_left, ~swing_left), dim=1)
  planned = latch_swing_targets(planned, target, swing_left)
  touched = touchdowns(was_down, down) & count[:, None] & ~planned.isnan().any(dim=-1)
  dist = torch.linalg.norm(feet - planned, dim=-1)
  error = torch.where(touched, dist, torch.full_like(dist, torch.nan))
  # One touchdown per swing: a landing's contact chatter, or a later scuff of the stance foot,
  # is not another landing on that swing's target. The foot's next swing latches a new one.
  planned = torch.where((touched & ~swing)[..., None], torch.nan, planned)
  return planned, error, touched & ~swing


def update_reach(reach, away, count):
  """`reach` ``[N]`` [m], the farthest each robot's base has been from the staircase's centre
  in its first episode, after a step that left it `away` ``[N]`` [m] from it. Only robots
  `count` ``[N]`` (bool: still in their first episode and not reset by this step, whose base is
  then the next episode's) move it, so the last step of a fall or a time-out is not counted
  (at most one control step of travel, 4 cm at 2 m/s)."""
  import torch

  return torch.where(count, torch.maximum(reach, away), reach)


def update_outcome(alive, success, fell, reached, terminated, truncated):
  """One step of the traversal bookkeeping, per robot (all ``[N]`` bool).

  Only a robot's first episode counts: reaching the far edge while it still stands is a
  success; a termination (a fall) before that is a failure; a timeout is neither (it counts
  as a failure in the ratio, since it did not succeed). Once decided, a robot stays decided,
  whatever its auto-reset does next.
  """
  success = success | (alive & reached & ~terminated)
  fell = fell | (alive & terminated & ~success)
  alive = alive & ~(terminated | truncated | success)
  return alive, success, fell


MAX_RISE_M, MAX_SPEED_MPS = 0.5, 5.0
"""Beyond these a stair or a command is no experiment for a humanoid: refused."""


def check_eval_args(which: str, args: EvalArgs, policies: dict[str, Path]) -> None:
  """Everything checked before the first rollout: values (an error naming the option), the
  output directory, each policy's loadability and contract; one warning line per speed outside a
  policy's trained command band (the paper's 2.0 m/s is, for every stage)."""
  from faststair.engines import check_threads, resolve_engine
  from faststair.rl.checkpoints import load_checkpoint
  from faststair.rl.contract import PolicyContract
  from faststair.rl.launch import resolve_device
  from faststair.utils.checks import output_dir, require_range, warn_outside

  if args.num_robots < 1:
    raise FastStairInputError(f"--num-robots must be >= 1, got {args.num_robots}")
  check_threads(args.threads)
  resolve_engine(args.engine, resolve_device(args.device))
  if args.engine == "mujoco" and args.perception != "ground-truth":
    raise FastStairInputError(
      f"--perception {args.perception}: the camera's depth rays run on --engine mjlab only"
    )
  require_range("--duration", args.duration, 0.0, 3600.0, lo_open=True, unit="s")
  require_range("--step-height", args.step_height, 0.0, MAX_RISE_M, lo_open=True, unit="m")
  require_range("--tread", args.tread, 0.1, 2.0, unit="m")
  speeds = list(getattr(args, "speeds", ()))
  option = "--speeds"
  if which == "velocity":
    lo, hi = (require_range("--vx-range", v, -MAX_SPEED_MPS, MAX_SPEED_MPS) for v in args.vx_range)
    if lo > hi:
      raise FastStairInputError(f"--vx-range {args.vx_range}: the low end is above the high end")
    require_range("--resample-s", args.resample_s, 0.0, lo_open=True, unit="s")
    speeds, option = [lo, hi], "--vx-range"
  if not speeds:
    raise FastStairInputError("--speeds: give at least one speed")
  for v in speeds:
    require_range(option, v, -MAX_SPEED_MPS, MAX_SPEED_MPS, unit="m/s")
  output_dir("--out", args.out)
  from faststair.utils.video_options import refuse_unused

  recording = args.video_dir is not None
  refuse_unused(args, ("video_seconds", "video_width", "video_height"), recording, "--video-dir")
  if recording:
    _check_video_args(args, policies)
  for name, ckpt in policies.items():
    contract = PolicyContract.of_checkpoint(ckpt)
    contract.check_weights(load_checkpoint(ckpt), ckpt)
    control_dt = contract.control.control_dt
    if args.duration < control_dt:  # zero steps: no result, NaN metrics
      raise FastStairInputError(
        f"--duration {args.duration} is shorter than {name}'s control step ({control_dt} s)"
      )
    if recording and args.video_seconds < control_dt:  # a clip without a frame
      raise FastStairInputError(
        f"--video-seconds {args.video_seconds} is shorter than {name}'s control step "
        f"({control_dt} s)"
      )
    band = contract.spec.lin_vel_x
    for v in speeds:
      warn_outside(option, v, band, f"{name}'s ({contract.stage}) trained v_x band")


def _check_video_args(args: EvalArgs, policies: dict[str, Path]) -> None:
  """--video-dir and its options, its clips' names, and the machine's renderer (a missing
  OpenGL is refused here, before the first rollout)."""
  from faststair.utils.video import probe_renderer
  from faststair.utils.video_options import check_frame_size, check_video_dir, check_video_seconds

  check_video_seconds(args.video_seconds)
  check_frame_size(args.video_width, args.video_height)
  check_video_dir(args.video_dir)
  names = [n for p in policies for n in (p, f"{p} (camera)")]
  stems = {}
  for name in names:
    other = stems.setdefault(clip_stem(name), name)
    if other != name:
      raise FastStairInputError(
        f"--policy names {other!r} and {name!r} give the same --video-dir file name "
        f"{clip_stem(name)!r}: rename one"
      )
  probe_renderer()


def clip_stem(name: str) -> str:
  """A policy's name as a file name: runs of anything but letters, digits, '.', '-' -> '_'."""
  return re.sub(r"[^A-Za-z0-9.-]+", "_", name).strip("_") or "policy"


def video_path(args: EvalArgs, policy: str, condition: str) -> Path | None:
  """``DIR/<policy>_<condition>.mp4`` with --video-dir DIR, else None."""
  if args.video_dir is None:
    return None
  return Path(args.video_dir) / f"{clip_stem(policy)}_{condition}.mp4"


def run_eval(which: str, args: EvalArgs) -> EvalResults:
  import numpy as np

  from faststair.eval.figures import plot_foothold, plot_success, plot_velocity
  from faststair.eval.results import (
    EvalResults,
    FootholdEval,
    FootholdPoint,
    SpeedsRun,
    SuccessEval,
    SuccessPoint,
    VelocityEval,
    VelocityRun,
  )
  from faststair.utils.provenance import command_line

  policies = parse_policies(args.policy)
  check_eval_args(which, args, policies)
  runs: dict = {}
  modes = {"ground-truth": (False,), "camera": (True,), "both": (False, True)}[args.perception]
  for (name_, ckpt), camera in ((p, c) for p in policies.items() for c in modes):
    name = f"{name_} (camera)" if camera and args.perception == "both" else name_
    perception = "camera" if camera else "ground-truth"
    if which == "success":
      points = {}
      for v in args.speeds:
        clip = video_path(args, name, f"{v:g}mps")
        r = rollout(args, ckpt, up=args.direction == "up", vx=(v, v), camera=camera, video=clip)
        engine = r["engine"]
        points[float(v)] = SuccessPoint(
          success_ratio=float(r["success"].mean()),
          fall_ratio=float(r["fell"].mean()),
          median_reach_m=float(np.median(r["reach_m"])),
          video=r["video"],
        )
        p = points[float(v)]
        print(
          f"[eval success] {name} at {v:g} m/s: {100 * p.success_ratio:.1f} % of "
          f"{args.num_robots}, {100 * p.fall_ratio:.1f} % fell, median reach "
          f"{p.median_reach_m:.2f} m of {staircase.EDGE_M:g}"
        )
      runs[name] = SpeedsRun(
        checkpoint=str(ckpt), perception=perception, engine=engine, by_speed=points
      )
    elif which == "velocity":
      r = rollout(
        args,
        ckpt,
        vx=tuple(args.vx_range),
        resample_s=args.resample_s,
        camera=camera,
        video=video_path(args, name, "velocity"),
        terrain=args.terrain,
      )
      runs[name] = VelocityRun(
        checkpoint=str(ckpt),
        perception=perception,
        engine=r["engine"],
        mae=tuple(r["velocity_mae"].tolist()),
        median_mae=float(np.median(r["velocity_mae"])),
        mean_mae=float(np.mean(r["velocity_mae"])),
        fall_ratio=float(r["fell"].mean()),
        video=r["video"],
      )
      run = runs[name]
      print(
        f"[eval velocity] {name} on {args.terrain}: MAE median {run.median_mae:.3f}, mean "
        f"{run.mean_mae:.3f} m/s; {100 * run.fall_ratio:.1f} % of {args.num_robots} fell"
      )
    else:
      points = {}
      for v in args.speeds:
        r = rollout(args, ckpt, vx=(v, v), camera=camera, video=video_path(args, name, f"{v:g}mps"))
        engine = r["engine"]
        e = r["foothold_error"]
        points[float(v)] = FootholdPoint(
          mean_m=float(e.mean()) if e.size else float("nan"),
          touchdowns=int(e.size),
          late_touchdowns=r["late_touchdowns"],
          video=r["video"],
        )
        print(
          f"[eval foothold] {name} at {v:g} m/s: {points[float(v)].mean_m:.3f} m over {e.size} "
          f"touchdowns ({r['late_touchdowns']} late)"
        )
      runs[name] = SpeedsRun(
        checkpoint=str(ckpt), perception=perception, engine=engine, by_speed=points
      )
  if which == "success":
    experiment = SuccessEval(direction=args.direction, policies=runs)
  elif which == "velocity":
    lo, hi = args.vx_range
    experiment = VelocityEval(
      vx_range=(float(lo), float(hi)),
      resample_s=float(args.resample_s),
      terrain=args.terrain,
      policies=runs,
    )
  else:
    experiment = FootholdEval(policies=runs)
  results = EvalResults.of_run(command_line(), _jsonable(args), experiment)
  path = results.write(args.out)
  figure = {"success": plot_success, "velocity": plot_velocity, "foothold": plot_foothold}[which]
  figure(results, args.out / f"{which}.png")
  print(f"wrote {path} and {args.out / f'{which}.png'}")
  return results


def _jsonable(args) -> dict:
  return {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()}
