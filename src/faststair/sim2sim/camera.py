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
