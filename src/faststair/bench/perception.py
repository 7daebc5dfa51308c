"""`faststair bench perception`: camera-map error, coverage, cost and lag after a turn.

The robot's base is moved kinematically (no policy needed) through the 15 cm flight in plain
MuJoCo at a walking and a running speed, its head camera (the simulated D435i) feeding
`DepthMapFusion`; each frame the fused map is compared with the ray-cast truth on the cells
both know. A second run stands before the flight, turns 90 degrees in place at 1 rad/s and walks on
at 0.5 m/s; the lag after the turn is the time, from the end of the turn, until the front half
of the map (the cells the next footholds come from) is as well known as before the turn.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

from faststair.robots.registry import robot_spec
from faststair.robots.spec import RobotDescription, RobotSpec


@dataclass(kw_only=True)
class BenchPerceptionArgs:
  """Depth-camera map RMSE, coverage, per-frame cost and lag after a turn (plain MuJoCo)."""

  speeds: tuple[float, ...] = (0.5, 1.5)
  """Walking and running speeds [m/s]."""
  robot: str = "g1"
  """Robot: g1 (mjlab's Unitree G1) or oli (LimX Oli, from --robot-description)."""
  robot_description: RobotDescription = None
  rate_hz: float = 50.0
  """Camera frames per second (one per control step)."""
  out: Path | None = None

  def run(self) -> dict:
    return bench_perception(self)


class _Rig:
  """A kinematically moved robot on the 15 cm flight with its head camera."""

  def __init__(self, robot: RobotSpec):
    import mujoco

    from faststair.planner import centre_cell
    from faststair.sim2sim.camera import HeadCamera
    from faststair.sim2sim.raycast import MujocoMapScan, scene_model

    self.mujoco = mujoco
    self.model, self.layout = scene_model(robot, "stairs15")
    self.data = mujoco.MjData(self.model)
    mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
    self.stand_z = float(self.data.qpos[2])
    self.camera = HeadCamera(self.model, robot)
    self.truth = MujocoMapScan(self.model, robot.planner)
    self.front_row = centre_cell(robot.planner)[0] + 1
    """First map row ahead of the base's cell: rows from here on are the front half."""

  def frame(self, x: float, y: float, yaw: float, t: float) -> tuple[float, float, float, float]:
    """Place the base, fuse one frame; returns (RMSE over cells both know, coverage, front
    half coverage, ms)."""
    import numpy as np

    from faststair.utils.frames import quat_of_yaw

    d = self.data
    d.qpos[0:3] = (x, y, self.layout.height_at(x) + self.stand_z)
    d.qpos[3:7] = quat_of_yaw(yaw)
    self.mujoco.mj_kinematics(self.model, d)
    start = time.perf_counter()
    fused = self.camera.update(d, d.qpos[0:3], yaw, t)
    ms = 1e3 * (time.perf_counter() - start)
    truth = self.truth.world_heights(d.qpos[0:3], yaw)
    both = np.isfinite(fused) & np.isfinite(truth)
    rmse = float(np.sqrt(np.mean((fused - truth)[both] ** 2))) if both.any() else float("nan")
    front = np.isfinite(fused[self.front_row :]).mean()
    return rmse, float(np.isfinite(fused).mean()), float(front), ms


def bench_perception(args: BenchPerceptionArgs) -> dict:
  # numpy (and MuJoCo, in `_Rig`) is imported here, not at the top: `faststair bench
  # perception --help` must not wait for it.
  import numpy as np

  dt = 1.0 / args.rate_hz
  results: dict = {"speeds": {}}
  robot = robot_spec(args.robot, args.robot_description)
  for v in args.speeds:
    rig = _Rig(robot)
    lay = rig.layout
    x, t, rows = lay.start_x - 1.0, 0.0, []
    while x < lay.end_x + 0.5:
      rows.append(rig.frame(x, 0.0, 0.0, t))
      x, t = x + v * dt, t + dt
    a = np.array(rows)
    results["speeds"][f"{v:g}"] = {
      "map_rmse_m": float(np.nanmean(a[:, 0])),
      "coverage": float(a[:, 1].mean()),
      "ms_per_frame": float(statistics.median(a[:, 3])),
      "frames": len(rows),
    }
    r = results["speeds"][f"{v:g}"]
    print(
      f"[bench perception] {v:g} m/s: RMSE {100 * r['map_rmse_m']:.1f} cm over known cells, "
      f"coverage {100 * r['coverage']:.0f} %, {r['ms_per_frame']:.1f} ms per frame"
    )
  # The turn: 1 s standing before the flight, 90 deg in place at 1 rad/s, then 0.5 m/s on.
  rig = _Rig(robot)
  x, y, t, front = rig.layout.start_x - 0.6, 0.0, 0.0, []
  turn_start, turn_end = 1.0, 1.0 + math.pi / 2
  while t < turn_end + 4.0:
    yaw = min(max(t - turn_start, 0.0), math.pi / 2)
    if t > turn_end:
      y += 0.5 * dt
    front.append((t, rig.frame(x, y, yaw, t)[2]))
    t += dt
  before = statistics.mean(c for s, c in front if turn_start - 0.5 < s < turn_start)
  lag = next((s - turn_end for s, c in front if s >= turn_end and c >= 0.9 * before), float("nan"))
  after = next(c for s, c in front if s >= turn_end)
  results["turn"] = {
    "front_coverage_before": before,
    "front_coverage_after_turn": after,
    "lag_s": lag,
  }
  print(
    f"[bench perception] 90 deg turn: front half {100 * before:.0f} % known before, "
    f"{100 * after:.0f} % right after; back to 90 % of it {lag:.2f} s after the turn"
  )
  if args.out is not None:
    args.out.write_text(json.dumps(results, indent=2) + "\n")
  return results
