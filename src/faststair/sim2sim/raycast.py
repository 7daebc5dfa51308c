"""The map scan in plain MuJoCo: the planner's 37 x 25 grid of vertical rays (``mj_ray``).

`MujocoMapScan` casts the same pattern as the training sensor ``map_scan``
(`faststair.tasks.mdp.sensors.MapScanSensorCfg` with a `RaisedGridPatternCfg`):
rays start `origin_height` above the base, on a yaw-aligned grid centred under it, and only
see terrain geoms (group 0).
"""

from __future__ import annotations

import mujoco
import numpy as np

from faststair.planner import PlannerCfg, cell_centers
from faststair.utils.frames import yaw_to_world_xy


class MujocoMapScan:
  """Ray casts the planner's map layout from a base pose in a plain-MuJoCo model (the true
  terrain, as the training ``map_scan`` sensor sees it)."""

  def __init__(
    self,
    model: mujoco.MjModel,
    cfg: PlannerCfg,
    *,
    origin_height: float = 1.0,
    max_distance: float = 3.0,
    terrain_group: int = 0,
  ):
    self.model, self.cfg = model, cfg
    self.origin_height, self.max_distance = origin_height, max_distance
    x, y = (t.numpy().astype(np.float64) for t in cell_centers(cfg))
    self.grid = np.stack(np.meshgrid(x, y, indexing="ij"), -1)  # [H, W, 2], x-major
    self.geomgroup = np.zeros(6, dtype=np.uint8)
    self.geomgroup[terrain_group] = 1
    self._down = np.array([0.0, 0.0, -1.0])
    self._geomid = np.zeros(1, dtype=np.int32)

  def world_heights(self, data: mujoco.MjData, base_pos: np.ndarray, yaw: float) -> np.ndarray:
    """Terrain heights ``[H, W]`` (world z; NaN where a ray misses within max_distance)."""
    ray_xy = base_pos[:2] + yaw_to_world_xy(self.grid, yaw)  # [H, W, 2] world
    z0 = base_pos[2] + self.origin_height
    out = np.full(ray_xy.shape[:2], np.nan)
    pnt = np.zeros(3)
    for idx in np.ndindex(out.shape):
      pnt[:] = (*ray_xy[idx], z0)
      dist = mujoco.mj_ray(self.model, data, pnt, self._down, self.geomgroup, 1, -1, self._geomid)
      if 0 <= dist <= self.max_distance:
        out[idx] = z0 - dist
    return out
