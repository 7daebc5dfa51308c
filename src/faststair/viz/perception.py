"""`faststair plot perception`: one depth frame, its points over the stairs, and the
reconstructed next to the true elevation map (the robot stands before the 15 cm flight)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from faststair.robots.spec import RobotDescription


@dataclass(kw_only=True)
class PlotPerceptionArgs:
  """Depth camera -> elevation map on the 15 cm stairs: depth, points, fused vs true map."""

  out: Path = Path("perception.png")
  robot: str = "g1"
  """Robot: g1 (mjlab's Unitree G1) or oli (LimX Oli, from --robot-description)."""
  robot_description: RobotDescription = None
  distance: float = 0.5
  """Distance from the robot to the first riser [m]."""
  frames: int = 5
  """Frames fused while the robot is carried 5 cm forward per frame."""

  def run(self) -> dict:
    return plot_perception(self)


def plot_perception(args: PlotPerceptionArgs) -> dict:
  # Imported here, not at the top: `faststair plot perception --help` must not wait for them.
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  import mujoco
  import numpy as np

  from faststair.robots import robot_spec
  from faststair.sim2sim.camera import HeadCamera
  from faststair.sim2sim.raycast import MujocoMapScan, scene_model

  robot = robot_spec(args.robot, args.robot_description)
  model, layout = scene_model(robot, "stairs15")
  data = mujoco.MjData(model)
  mujoco.mj_resetDataKeyframe(model, data, 0)
  camera = HeadCamera(model, robot)
  truth_map = MujocoMapScan(model, robot.planner)
  for f in range(args.frames):
    data.qpos[0] = layout.start_x - args.distance + 0.05 * f
    mujoco.mj_forward(model, data)
    fused = camera.update(data, data.qpos[0:3], 0.0, 0.02 * f)
  noisy, points, valid, cam_cfg = camera.depth, camera.points, camera.valid, camera.cfg
  truth = truth_map.world_heights(data.qpos[0:3], 0.0)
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
