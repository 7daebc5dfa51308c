"""A simulated depth camera in plain MuJoCo: one ``mj_multiRay`` bundle from the lens.

Only terrain geoms (group 0) are seen: the robot's own legs, which a real head camera does
see at times, would need masking on the robot too.
"""

from __future__ import annotations

import mujoco
import numpy as np

from faststair.perception.camera import DepthCameraCfg, pixel_rays


def look_rotation(pitch_down: float, yaw: float = 0.0) -> np.ndarray:
  """Camera-to-world rotation of a camera facing along `yaw`, tilted `pitch_down` [rad] below
  the horizon (OpenCV axes: x right, y down, z forward)."""
  cy, sy = np.cos(yaw), np.sin(yaw)
  cp, sp = np.cos(pitch_down), np.sin(pitch_down)
  forward = np.array([cy * cp, sy * cp, -sp])
  right = np.array([sy, -cy, 0.0])
  down = np.cross(forward, right)
  return np.stack((right, down, forward), axis=1)


def render_depth(
  model: mujoco.MjModel,
  data: mujoco.MjData,
  cfg: DepthCameraCfg,
  cam_pos: np.ndarray,
  cam_rot: np.ndarray,
  terrain_group: int = 0,
) -> np.ndarray:
  """Ideal z-depth image ``[h, w]`` (NaN where no terrain is hit within max_depth)."""
  rays = pixel_rays(cfg).numpy().astype(np.float64)  # unit z-depth, camera frame
  dirs_w = rays @ cam_rot.T
  norms = np.linalg.norm(dirs_w, axis=1)
  unit = dirs_w / norms[:, None]
  n = len(unit)
  group = np.zeros(6, dtype=np.uint8)
  group[terrain_group] = 1
  geomid = np.zeros(n, dtype=np.int32)
  dist = np.zeros(n)
  mujoco.mj_multiRay(
    model,
    data,
    np.asarray(cam_pos, dtype=np.float64),
    unit.ravel(),
    group,
    1,
    -1,
    geomid,
    dist,
    None,
    n,
    cfg.max_depth * 2,
  )
  depth = np.where(dist >= 0, dist / norms, np.nan)  # distance along the ray -> z-depth
  return depth.reshape(cfg.height, cfg.width)


class HeadCamera:
  """The robot's simulated D435i in plain MuJoCo, fused frame by frame into the planner's map.

  Mounted as `RobotSpec.head_camera` says (body, offset, pitch); each `update` renders the
  ideal depth, applies the D435i's noise and dropouts, back-projects it and fuses it.
  """

  def __init__(self, model: mujoco.MjModel, robot, *, seed: int = 0):
    import math

    import torch

    from faststair.perception import DepthMapFusion

    self.model, self.torch = model, torch
    self.cfg = DepthCameraCfg()
    body, mount, pitch = robot.head_camera
    self.body_id = model.body(f"robot/{body}").id
    self.mount = np.array(mount, dtype=np.float64)
    self.pitch = math.radians(pitch)
    self.mapper = DepthMapFusion(robot.planner, 1)
    self.gen = torch.Generator().manual_seed(seed)
    self.depth = self.points = self.valid = None
    """The last frame: noisy depth ``[1, h, w]``, world points ``[1, N, 3]``, validity."""

  def pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """Camera position and camera-to-world rotation (it yaws with its body, tilt fixed)."""
    from faststair.utils.frames import yaw_of_matrix

    rot = data.xmat[self.body_id].reshape(3, 3)
    pos = data.xpos[self.body_id] + rot @ self.mount
    return pos, look_rotation(self.pitch, float(yaw_of_matrix(rot)))

  def update(self, data: mujoco.MjData, base_pos: np.ndarray, yaw: float, t: float) -> np.ndarray:
    """Fuse one frame; the robot-centred map ``[H, W]`` (world heights, NaN = unknown)."""
    from faststair.perception import backproject, corrupt_depth

    torch = self.torch
    pos, rot = self.pose(data)
    ideal = render_depth(self.model, data, self.cfg, pos, rot)
    self.depth = corrupt_depth(torch.tensor(ideal, dtype=torch.float32)[None], self.cfg, self.gen)
    f32 = dict(dtype=torch.float32)
    self.points, self.valid = backproject(
      self.depth, self.cfg, torch.tensor(pos, **f32)[None], torch.tensor(rot, **f32)[None]
    )
    base = torch.tensor(np.asarray(base_pos), **f32)[None]
    return self.mapper.update(self.points, self.valid, base, torch.tensor([yaw], **f32), t)[
      0
    ].numpy()
