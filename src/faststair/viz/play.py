"""`faststair play CHECKPOINT`: a trained policy climbing stairs, in the browser or as an MP4.

Any FastStair checkpoint (stage 1, either expert, the unified LoRA policy, a baseline) for
either robot: its policy contract names the stage and robot, and the play task of that stage
(no observation noise, pushes or curriculum) is built on one inverted-pyramid staircase, a
few robots each in its own pit with flights leading up on every side. Without ``--video`` it
opens mjlab's browser viewer (viser, `faststair.viz.viewer.PlayViewer`) at
http://localhost:PORT: playback controls, the twist command's joystick sliders (Commands >
Twist > Enable), the command terms' debug visuals (velocity arrows, the planner's footholds),
the reward plots and the stage directory's other checkpoints. With ``--video PATH`` it records
``--video-seconds`` of the run headless instead, into that one MP4, through mjlab's offscreen
renderer with the debug visuals, robot 0 seen as `faststair eval --video-dir` sees it
(`faststair.tasks.env.offscreen_video_cfg`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import tyro

from faststair.robots.spec import RobotDescription
from faststair.tasks.names import ACTOR_GROUP
from faststair.utils.errors import FastStairInputError, InputFileNotFound, InputIsADirectory

if TYPE_CHECKING:  # torch, mjlab and viser are imported where they run: `--help` must not wait
  import torch
  from mjlab.envs import ManagerBasedRlEnvCfg

  from faststair.rl.contract import PolicyContract
  from faststair.viz.viewer import PlayViewer

MAX_PATCHES = 8
"""Staircases side by side at most: one per robot up to this many, then robots share them."""
VIEW_DISTANCE_M, VIEW_ELEVATION_DEG = 4.0, 20.0
"""The browser viewer's camera: distance from the tracked torso [m], angle above level [deg]."""
"""A stage directory's checkpoint names (what `faststair train` writes)."""


@dataclass(kw_only=True)
class PlayArgs:
  """Watch a checkpoint climb stairs in mjlab's browser viewer, or record it to an MP4 (on the
  mjlab engine only: the viewer and the renderer read MuJoCo Warp's model)."""

  checkpoint: tyro.conf.Positional[Path]
  """RUN/<stage>/model_<iter>.pt of any stage; the contract.json beside it names stage and robot."""
  port: int = 8080
  """The viewer's port, http://localhost:PORT (taken: the next free one; 0: any free one)."""
  rise: float = 0.15
  """Stair rise [m]."""
  num_envs: int = 4
  """Robots, each on its own staircase (up to 8 staircases, then they share)."""
  speed: float | None = None
  """A fixed forward command [m/s] for every robot; default: the stage's play commands,
  redrawn every 10 s (the viewer's Twist sliders override them for the robot shown)."""
  device: str = "auto"
  """cpu, cuda, cuda:N, or auto (cuda:0 when CUDA is available)."""
  robot_description: RobotDescription = None
  video: Path | None = None
  """Record the run into this MP4 (*.mp4), headless, instead of opening the viewer."""
  video_seconds: float = 5.0
  """With --video: seconds recorded [s], at the policy's rate (a clip that
  plays in real time)."""
  video_width: int = 640
  """With --video: frame width [px] (a multiple of 16)."""
  video_height: int = 480
  """With --video: frame height [px] (a multiple of 16)."""
  seed: int = 0

  def run(self) -> dict:
    return play(self)


def check_args(args: PlayArgs) -> None:
  """The values, before anything is loaded: each error names its option."""
  from faststair.eval.mjlab_eval import MAX_RISE_M, MAX_SPEED_MPS
  from faststair.utils.checks import require_range

  ckpt = Path(args.checkpoint)
  if ckpt.is_dir():
    raise InputIsADirectory(f"checkpoint {ckpt} is a directory; give its model_<iter>.pt")
  if not ckpt.is_file():
    raise InputFileNotFound(f"checkpoint {ckpt}: no such file")
  if ckpt.suffix.lower() == ".onnx":
    raise FastStairInputError(
      f"checkpoint {ckpt} is an exported ONNX policy; play runs the torch checkpoint it was "
      "exported from (RUN/<stage>/model_<iter>.pt), `faststair sim2sim --policy` runs ONNX"
    )
  if not 0 <= args.port <= 65535:
    raise FastStairInputError(f"--port {args.port} is outside [0, 65535]")
  if not 1 <= args.num_envs <= 4096:
    raise FastStairInputError(f"--num-envs {args.num_envs} is outside [1, 4096]")
  require_range("--rise", args.rise, 0.0, MAX_RISE_M, lo_open=True, unit="m")
  if args.speed is not None:
    require_range("--speed", args.speed, -MAX_SPEED_MPS, MAX_SPEED_MPS, unit="m/s")
  from faststair.utils.video_options import refuse_unused

  refuse_unused(args, ("video_seconds", "video_width", "video_height"), args.video is not None)
  if args.video is not None:
    from faststair.rl.contract import PolicyContract
    from faststair.utils.video import probe_renderer
    from faststair.utils.video_options import (
      check_frame_size,
      check_video_path,
      check_video_seconds,
    )

    # At least one of the policy's control steps (its contract, a small JSON file: read now).
    check_video_seconds(args.video_seconds, PolicyContract.of_checkpoint(ckpt).control.control_dt)
    check_frame_size(args.video_width, args.video_height)
    check_video_path(args.video)
    probe_renderer()  # no OpenGL: say so now, not after loading and building


def play_env_cfg(args: PlayArgs, contract: PolicyContract) -> ManagerBasedRlEnvCfg:
  """The play task of the checkpoint's stage on `args.num_envs` robots, each in the pit of an
  inverted-pyramid staircase of `args.rise` (one staircase per robot, up to `MAX_PATCHES`)."""
  from faststair.robots import robot_spec
  from faststair.tasks.stairs_env_cfg import (
    fixed_forward_command,
    single_staircase,
    stairs_env_cfg,
  )
  from faststair.utils.checks import warn_outside

  robot = robot_spec(contract.robot, args.robot_description or contract.robot_description)
  contract.require(args.checkpoint, robot=robot.name, control_dt=robot.control_dt)
  cfg = stairs_env_cfg(robot, contract.spec, play=True)
  cfg.scene.num_envs = args.num_envs
  cfg.seed = args.seed
  cfg.scene.terrain.terrain_generator.seed = args.seed
  single_staircase(
    cfg, rise=args.rise, up=True, platform_width=2.0, num_cols=min(args.num_envs, MAX_PATCHES)
  )
  if args.speed is not None:
    band = contract.spec.lin_vel_x
    warn_outside("--speed", args.speed, band, f"the {contract.stage} policy's trained v_x band")
    fixed_forward_command(cfg, args.speed)
  # The viewer's reward bars: every term (mjlab shows 20 and warns about the rest).
  cfg.viewer.reward_bar_max_terms = max(cfg.viewer.reward_bar_max_terms, len(cfg.rewards))
  if args.video is not None:
    from faststair.tasks.env import offscreen_video_cfg

    offscreen_video_cfg(cfg, args.video_width, args.video_height)
  else:
    # Above the flights around the robot's pit, looking down on it: mjlab's G1 view (3 m away,
    # 5 deg from level) stands inside the stairs. mjviser counts the elevation up from level,
    # MuJoCo's cameras down.
    cfg.viewer.distance, cfg.viewer.elevation = VIEW_DISTANCE_M, VIEW_ELEVATION_DEG
  return cfg


def _check_layout(env, contract: PolicyContract, checkpoint: Path) -> None:
  """The built task's actor observation is the one the policy was trained on."""
  om = env.observation_manager
  dims = (int(d[0]) for d in om.group_obs_term_dim[ACTOR_GROUP])
  layout = tuple(zip(om.active_terms[ACTOR_GROUP], dims, strict=True))
  if layout != contract.actor_obs_layout:
    raise FastStairInputError(
      f"{checkpoint}: the {contract.stage} play task's actor observation {layout} is not the "
      f"one its policy contract records {contract.actor_obs_layout}"
    )


def _load(checkpoint: Path, device: str) -> tuple[torch.nn.Module, PolicyContract]:
  from faststair.rl.contract import load_policy

  actor, contract = load_policy(checkpoint)
  return actor.to(device), contract


def _checkpoint_manager(checkpoint: Path, device: str):
  """The viewer's Checkpoints tab: the stage directory's ``model_<iter>.pt`` files, in
  iteration order, any of which can replace the running policy (same policy contract)."""
  from mjlab.viewer.viser.viewer import CheckpointManager, format_time_ago

  from faststair.rl.checkpoints import list_checkpoints

  stage_dir = Path(checkpoint).parent

  def available() -> list[tuple[str, str]]:
    now = time.time()
    found = reversed(list_checkpoints(stage_dir))  # oldest first
    return [(c.path.name, format_time_ago(int(now - c.path.stat().st_mtime))) for c in found]

  return CheckpointManager(
    current_name=Path(checkpoint).name,
    fetch_available=available,
    load_checkpoint=lambda name: _load(stage_dir / name, device)[0],
  )


def _prepare(args: PlayArgs):
  """Checked args -> (actor on the device, contract, task config, device)."""
  from faststair.rl.launch import resolve_device

  check_args(args)
  device = resolve_device(args.device)
  actor, contract = _load(args.checkpoint, device)
  return actor, contract, play_env_cfg(args, contract), device


def _vec_env(cfg, contract: PolicyContract, checkpoint: Path, device: str, render_mode=None):
  """The env as rsl_rl sees it (mjlab's wrapper: the policy's action clip, reset once)."""
  from mjlab.rl import RslRlVecEnvWrapper

  from faststair.engines import make_env

  env = make_env(cfg, device, engine="mjlab", render_mode=render_mode)
  try:
    _check_layout(env, contract, checkpoint)
    return RslRlVecEnvWrapper(env, clip_actions=contract.clip_actions)
  except BaseException:
    env.close()
    raise


def open_viewer(args: PlayArgs) -> PlayViewer:
  """The browser viewer on the checkpoint's play task, its server up (`PlayViewer.url`):
  ``run()`` steps and shows it until Ctrl+C or ``stop()``; then close ``viewer.env``."""
  from faststair.viz.viewer import PlayViewer

  actor, contract, cfg, device = _prepare(args)
  env = _vec_env(cfg, contract, args.checkpoint, device)
  try:
    return PlayViewer(
      env, actor, port=args.port, checkpoint_manager=_checkpoint_manager(args.checkpoint, device)
    )
  except BaseException:
    env.close()
    raise


def record_video(args: PlayArgs) -> dict:
  """``args.video_seconds`` of the play task into the MP4 ``args.video``: an offscreen
  frame (the command terms' debug visuals drawn) before each step that starts a frame period,
  at the nearest whole division of the control rate to 30 fps, as eval's and sim2sim's clips
  (`frame_stride`): real time."""
  import torch

  from faststair.utils.video import Mp4Writer
  from faststair.utils.video_options import frame_stride

  actor, contract, cfg, device = _prepare(args)
  t0 = time.perf_counter()
  control_dt = contract.control.control_dt
  steps = round(args.video_seconds / control_dt)  # >= 1: `check_args`'s `check_video_seconds`
  stride = frame_stride(control_dt)
  fps = contract.control.hz / stride
  with Mp4Writer(args.video, fps=fps) as writer:
    vec = _vec_env(cfg, contract, args.checkpoint, device, render_mode="rgb_array")
    env = vec.unwrapped
    try:
      built = time.perf_counter()
      obs = vec.get_observations()
      with torch.inference_mode():
        for step in range(steps):
          if step % stride == 0:
            writer.append(env.render())
          obs, *_ = vec.step(actor(obs))
    finally:
      env.close()
  done = time.perf_counter()
  print(
    f"wrote {args.video} ({writer.frames} frames, {args.video_width} x {args.video_height}, "
    f"{fps:.3g} fps; {done - built:.1f} s for {steps} steps of {control_dt:g} s)"
  )
  return {
    "video": str(args.video),
    "frames": writer.frames,
    "build_s": built - t0,
    "record_s": done - built,
  }


def play(args: PlayArgs) -> dict:
  if args.video is not None:
    return record_video(args)
  t0 = time.perf_counter()
  viewer = open_viewer(args)
  print(
    f"[faststair] play: {args.checkpoint}, {args.num_envs} robots on {100 * args.rise:g} cm "
    f"stairs ({time.perf_counter() - t0:.1f} s to start): open {viewer.url} (Ctrl+C stops)",
    flush=True,
  )
  try:
    viewer.run()
  finally:
    viewer.env.close()
  return {"url": viewer.url, "steps": viewer.get_status().step_count}
