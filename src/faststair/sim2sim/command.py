"""`faststair sim2sim`: its options and the run they ask for (the scene's command profile,
the results), on the simulator of `faststair.sim2sim.runner`.

Kept apart from the simulator, which imports MuJoCo, numpy and torch at its top, so that
`faststair sim2sim --help` loads only this module.
"""

from __future__ import annotations

import contextlib
import csv
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from faststair.robots.spec import RobotDescription
from faststair.utils.errors import FastStairInputError
from faststair.utils.video_options import VIDEO_FPS

if TYPE_CHECKING:
  from faststair.rl.export import PolicyMetadata
  from faststair.rl.sim2sim_result import Sim2SimResult


@dataclass(kw_only=True)
class Sim2SimArgs:
  """Run an exported policy on the task, one robot: the 15 cm stairs or the 33-step tower."""

  policy: Path
  """policy.onnx from `faststair export` (or RUN_DIR/policy.onnx from the pipeline)."""
  scene: Literal["stairs15", "tower"] = "stairs15"
  duration: float | None = None
  """Seconds to simulate (default: 24 for stairs15, 30 for the tower)."""
  out: Path = Path("sim2sim")
  """Directory for SCENE.json (results), SCENE.csv (the trajectory) and SCENE.png."""
  gait_freq: float = 1.25
  """Stepping frequency f of the gait clock [Hz] (training drew it from [1.0, 1.5])."""
  max_speed: float = 1.6
  """Peak commanded forward speed [m/s]."""
  perception: Literal["ground-truth", "camera"] = "ground-truth"
  """Where the policy's elevation map comes from: ray casts of the true terrain, or the
  simulated head-mounted D435i through `faststair.perception` (depth noise, dropouts, fusion)."""
  robot: str | None = None
  """The robot the policy must be for (g1, oli); default: whichever its metadata names."""
  robot_description: RobotDescription = None
  engine: Literal["auto", "mujoco", "mjlab"] = "auto"
  """The engine of the one-env task: mujoco (MuJoCo C, the CPU engine), mjlab (MuJoCo Warp,
  a simulator other than the one a CPU-trained policy learnt on), or auto (mujoco; mjlab for
  --perception camera, whose depth rays run there only)."""
  video: Path | None = None
  """Also render the run into this MP4: a camera that follows the robot from the side (on the
  tower from outside the ring), offscreen (EGL or OSMesa; see the README)."""
  video_width: int = 640
  """Width of --video's frames [pixels, a multiple of 16]."""
  video_height: int = 480
  """Height of --video's frames [pixels, a multiple of 16]."""
  video_fps: float = VIDEO_FPS
  """--video's frame rate, rounded to a whole number of control steps per frame so the clip
  plays in real time (30 -> 25 fps at the G1's 50 Hz)."""

  def run(self) -> Sim2SimResult:
    return run_sim2sim(self)


def _warn_untrained(args: Sim2SimArgs, meta: PolicyMetadata) -> None:
  """One line for a legal command outside what the policy was trained on (its stage's
  forward-speed band, the task's gait-frequency range)."""
  from faststair.tasks.mdp.foothold_command import FootholdCommandCfg
  from faststair.utils.checks import warn_outside

  spec = meta.spec  # an older export's renamed stage by today's name
  band = spec.lin_vel_x
  warn_outside("--max-speed", args.max_speed, band, f"the {spec.name} policy's trained v_x band")
  freq = FootholdCommandCfg.__dataclass_fields__["gait_freq_range"].default
  warn_outside("--gait-freq", args.gait_freq, freq, "the trained gait frequencies")


def run_sim2sim(args: Sim2SimArgs) -> Sim2SimResult:
  """The run `args` asks for: SCENE.json, SCENE.csv and SCENE.png in ``--out``."""
  import numpy as np

  from faststair.sim2sim.runner import Sim2Sim
  from faststair.terrain.scenes import TowerLayout
  from faststair.utils.checks import output_dir, require_range

  if args.duration is not None:
    require_range("--duration", args.duration, 0.0, 3600.0, lo_open=True, unit="s")
  require_range("--gait-freq", args.gait_freq, 0.0, 4.0, lo_open=True, unit="Hz")
  require_range("--max-speed", args.max_speed, 0.0, 5.0, unit="m/s")
  from faststair.sim2sim.runner import sim2sim_engine

  sim2sim_engine(args.engine, args.perception)  # the camera on mujoco: refused now
  from faststair.rl.export import PolicyMetadata

  control_dt = PolicyMetadata.from_onnx(args.policy).control.control_dt
  if args.duration is not None and args.duration < control_dt:
    raise FastStairInputError(
      f"--duration {args.duration} is shorter than one control step ({control_dt})"
    )
  output_dir("--out", args.out)
  if args.video is not None:
    from faststair.utils.video import probe_renderer
    from faststair.utils.video_options import check_frame_size, check_video_path, frame_stride

    check_video_path(args.video)
    check_frame_size(args.video_width, args.video_height)
    frame_stride(control_dt, args.video_fps)
    probe_renderer()  # no OpenGL: said now, before the simulator is built
  sim = Sim2Sim(
    args.policy,
    args.scene,
    args.gait_freq,
    args.perception,
    args.robot_description,
    args.robot,
    command=scene_command(args.scene, args.max_speed),
    engine=args.engine,
  )
  _warn_untrained(args, sim.meta)
  duration = args.duration or (24.0 if args.scene == "stairs15" else 30.0)
  steps = int(round(duration / sim.control_dt))
  with contextlib.ExitStack() as stack:
    video = None
    if args.video is not None:
      from faststair.sim2sim.recording import SimVideo

      # Before the first step: a machine that cannot render says so now, not after the run.
      video = stack.enter_context(
        SimVideo(
          sim,
          args.scene,
          args.video,
          width=args.video_width,
          height=args.video_height,
          fps=args.video_fps,
        )
      )
    try:
      rows, computes, fell_at, top_at, wall = _rollout(sim, steps, video)
    finally:
      sim.close()
  computes_ms = 1e3 * np.array(computes)
  from faststair.rl.sim2sim_result import (
    MapQuality,
    Sim2SimResult,
    Sim2SimVideo,
    StairsOutcome,
    TowerOutcome,
  )
  from faststair.utils.provenance import command_line

  layout = sim.layout
  outcome: StairsOutcome | TowerOutcome
  if isinstance(layout, TowerLayout):
    outcome = TowerOutcome(
      steps=layout.steps,
      rise_m=layout.rise,
      reached_top=top_at is not None,
      time_to_top_s=top_at,
      paper_time_to_top_s=12.0,
    )
  else:
    outcome = StairsOutcome(
      rise_m=layout.rise,
      final_x_m=float(rows[-1][3]),
      passed_descent=bool(rows[-1][3] > layout.end_x),
    )
  simulated = rows[-1][0]  # --duration is at least one control step: one row at least
  clip = None
  if video is not None:
    clip = Sim2SimVideo(
      path=str(args.video),
      fps=video.fps,
      frames=video.frames,
      render_ms_mean=1e3 * video.render_s / max(video.frames, 1),
    )
  quality = None
  if sim.map_errors:
    err = np.array(sim.map_errors)
    quality = MapQuality(
      rmse_m=float(np.nanmean(err[:, 0])),
      coverage=float(err[:, 1].mean()),
      perception_ms_mean=float(np.mean(sim.perception_ms)),
    )
  result = Sim2SimResult(
    scene=args.scene,
    command=command_line(),
    policy=str(args.policy),
    perception=args.perception,
    simulated_s=simulated,
    fell_at_s=fell_at,
    control_rate_hz=1.0 / sim.control_dt,
    real_time_factor=simulated / wall,
    compute_ms_mean=float(computes_ms.mean()),
    compute_ms_max=float(computes_ms.max()),
    deadline_misses=int((computes_ms > 1e3 * sim.control_dt).sum()),
    peak_speed_mps=float(max(r[2] for r in rows)),
    outcome=outcome,
    video=clip,
    map_quality=quality,
    engine=sim.engine,
  )
  args.out.mkdir(parents=True, exist_ok=True)
  with open(args.out / f"{args.scene}.csv", "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(("t_s", "cmd_vx_mps", "meas_vx_mps", "x_m", "y_m", "z_m"))
    w.writerows(rows)
  result.write(args.out)
  _plot(args, rows, result)
  print(json.dumps(result.to_json(), indent=2))
  return result


def scene_command(scene: str, max_speed: float):
  """The scene's command profile (`faststair.sim2sim.runner.CommandProfile`): on stairs15
  the forward ramp up to `max_speed` and back (`stairs_profile`); on the tower the circle
  follower (`tower_command`) at a speed ramped up to `max_speed` over the first 3 s."""
  import numpy as np

  from faststair.sim2sim.runner import stairs_profile, tower_command

  if scene == "stairs15":
    return lambda sim: np.array([stairs_profile(sim.time, max_speed), 0.0, 0.0])
  if scene == "tower":
    return lambda sim: tower_command(
      sim.layout, sim.base_pos(), sim.base_yaw(), min(max_speed, max_speed * sim.time / 3.0)
    )
  raise ValueError(f"unknown scene {scene!r}")


def _rollout(sim, steps: int, video) -> tuple:
  """`steps` control steps of the scene's command profile, until a fall: (rows of
  (t, commanded v_x, measured v_x, x, y, z), compute times [s], fall time or None, time the
  tower's top was reached or None, wall time [s] without the video's rendering)."""
  from faststair.terrain.scenes import TowerLayout

  rows, computes, fell_at, top_at = [], [], None, None
  wall_start = time.perf_counter()
  for step in range(steps):
    if video is not None:
      video.frame(step)
    command = sim.commanded()  # the twist the policy acts on in this step
    computes.append(sim.step())
    x, y, z = sim.base_pos()  # after a fall, the terminal state (the env does not reset)
    rows.append((round(sim.time, 4), command[0], sim.forward_speed(), x, y, z))
    if sim.fallen():
      fell_at = sim.time
      break
    if isinstance(sim.layout, TowerLayout) and top_at is None:  # standing, not falling, there
      if sim.lowest_sole() >= sim.layout.top_height - 0.03:
        top_at = sim.time
  # The real-time factor is the simulator's and the policy's: rendering is not part of it.
  wall = time.perf_counter() - wall_start - (video.render_s if video is not None else 0.0)
  return rows, computes, fell_at, top_at, wall


def _plot(args: Sim2SimArgs, rows: list, result: Sim2SimResult) -> None:
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  import numpy as np

  a = np.array(rows)
  fig, axes = plt.subplots(1, 2, figsize=(11, 4))
  axes[0].plot(a[:, 0], a[:, 1], label="commanded")
  axes[0].plot(a[:, 0], a[:, 2], label="measured")
  axes[0].set_xlabel("time [s]")
  axes[0].set_ylabel("forward velocity [m/s]")
  axes[0].legend()
  if args.scene == "tower":
    axes[1].plot(a[:, 0], a[:, 5])
    axes[1].set_ylabel("base height [m]")
    axes[1].set_xlabel("time [s]")
    tower = result.outcome
    top = "reached the top" if tower.reached_top else "did not reach the top"
    fig.suptitle(
      f"Tower: 33 steps x 17 cm, {top}"
      + (f" in {tower.time_to_top_s:.1f} s" if tower.reached_top else "")
    )
  else:
    axes[1].plot(a[:, 3], a[:, 5])
    axes[1].set_xlabel("x [m]")
    axes[1].set_ylabel("base height [m]")
    fig.suptitle("15 cm stairs: ascent and descent (paper Fig. 8)")
  fig.tight_layout()
  fig.savefig(args.out / f"{args.scene}.png", dpi=110)
  plt.close(fig)
