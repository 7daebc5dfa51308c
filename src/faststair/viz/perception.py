"""`faststair plot perception`: one depth frame, its points over the stairs, and the
reconstructed next to the true elevation map (the robot stands before the 15 cm flight)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


@dataclass(kw_only=True)
class PlotPerceptionArgs:
  """Depth camera -> elevation map on the 15 cm stairs: depth, points, fused vs true map."""

  out: Path = Path("perception.png")
  robot: str = "g1"
  distance: float = 0.5
  """Distance from the robot to the first riser [m]."""
  frames: int = 5
  """Frames fused while the robot is carried 5 cm forward per frame."""

  def run(self) -> dict:
    return plot_perception(self)


def plot_perception(args: PlotPerceptionArgs) -> dict:
  import mujoco
  import torch

  from faststair.perception import DepthCameraCfg, ElevationMapper, backproject, corrupt_depth
  from faststair.robots import robot_spec
  from faststair.sim2sim.camera import look_rotation, render_depth
  from faststair.sim2sim.raycast import ElevationMap
  from faststair.sim2sim.runner import build_model

  robot = robot_spec(args.robot)
  model, layout = build_model(robot.name, "stairs15")
  data = mujoco.MjData(model)
  mujoco.mj_resetDataKeyframe(model, data, 0)
  cam_cfg = DepthCameraCfg()
  mapper = ElevationMapper(robot.planner, 1)
  truth_map = ElevationMap(model, robot.planner)
  body, offset, pitch = robot.head_camera
  bid = model.body(f"robot/{body}").id
  gen = torch.Generator().manual_seed(0)
  for f in range(args.frames):
    data.qpos[0] = layout.start_x - args.distance + 0.05 * f
    mujoco.mj_forward(model, data)
    rot = data.xmat[bid].reshape(3, 3)
    cam_pos = data.xpos[bid] + rot @ np.array(offset)
    cam_rot = look_rotation(math.radians(pitch), math.atan2(rot[1, 0], rot[0, 0]))
    depth = render_depth(model, data, cam_cfg, cam_pos, cam_rot)
    noisy = corrupt_depth(torch.tensor(depth, dtype=torch.float32)[None], cam_cfg, gen)
    points, valid = backproject(
      noisy,
      cam_cfg,
      torch.tensor(cam_pos, dtype=torch.float32)[None],
      torch.tensor(cam_rot, dtype=torch.float32)[None],
    )
    base = torch.tensor(data.qpos[0:3], dtype=torch.float32)[None]
    fused = mapper.update(points, valid, base, torch.zeros(1), time=0.02 * f)[0].numpy()
  truth = truth_map.world_heights(data, data.qpos[0:3], 0.0)
  seen = np.isfinite(fused)
  rmse = float(np.sqrt(np.nanmean((fused - truth)[seen] ** 2)))
  within = float((np.abs(fused - truth)[seen] < 0.02).mean())

  fig, ax = plt.subplots(1, 4, figsize=(16, 4.2))
  im = ax[0].imshow(noisy[0].numpy(), cmap="magma")
  ax[0].set_title(f"depth, {cam_cfg.width} x {cam_cfg.height} (NaN: dropouts)")
  fig.colorbar(im, ax=ax[0], shrink=0.7, label="z-depth [m]")
  p = points[0][valid[0]].numpy()
  ax[1].scatter(p[:, 0], p[:, 2], s=1, c=p[:, 2], cmap="viridis")
  ax[1].set_xlabel("x [m]")
  ax[1].set_ylabel("z [m]")
  ax[1].set_title("back-projected points (side view)")
  ax[1].set_aspect("equal")
  vmin, vmax = np.nanmin(truth), np.nanmax(truth)
  for a, img, title in (
    (ax[2], truth, "true map (ray cast)"),
    (
      ax[3],
      fused,
      f"fused: RMSE {100 * rmse:.1f} cm, {100 * within:.0f} % within 2 cm, "
      f"{100 * seen.mean():.0f} % seen",
    ),
  ):
    im = a.imshow(
      img.T,
      origin="lower",
      cmap="terrain",
      vmin=vmin,
      vmax=vmax,
      aspect="equal",
      extent=(-0.925, 0.925, -0.625, 0.625),
    )
    a.set_title(title)
    a.set_xlabel("x [m] (forward)")
    a.set_ylabel("y [m]")
  fig.colorbar(im, ax=ax[3], shrink=0.7, label="height [m]")
  fig.tight_layout()
  args.out.parent.mkdir(parents=True, exist_ok=True)
  fig.savefig(args.out, dpi=100)
  plt.close(fig)
  print(
    f"wrote {args.out} (map RMSE {100 * rmse:.2f} cm, {100 * within:.0f} % of the seen cells "
    f"within 2 cm; {100 * seen.mean():.0f} % of the cells seen)"
  )
  return {"rmse_m": rmse, "within_2cm": within, "coverage": float(seen.mean())}
