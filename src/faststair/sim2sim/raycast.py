"""The elevation map in plain MuJoCo: the planner's 37 x 25 grid of vertical rays (``mj_ray``).

The same pattern as the training sensor (`faststair.tasks.mdp.sensors.RaisedGridPatternCfg`):
rays start `origin_height` above the base, on a yaw-aligned grid centred under it, and only
see terrain geoms (group 0).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from faststair.planner import PlannerCfg, cell_centers


class ElevationMap:
  """Ray casts the planner's map layout from a base pose in a plain-MuJoCo model."""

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
    c, s = math.cos(yaw), math.sin(yaw)
    gx, gy = self.grid[..., 0], self.grid[..., 1]
    px = base_pos[0] + c * gx - s * gy
    py = base_pos[1] + s * gx + c * gy
    z0 = base_pos[2] + self.origin_height
    out = np.full(gx.shape, np.nan)
    pnt = np.zeros(3)
    for idx in np.ndindex(gx.shape):
      pnt[:] = (px[idx], py[idx], z0)
      dist = mujoco.mj_ray(self.model, data, pnt, self._down, self.geomgroup, 1, -1, self._geomid)
      if 0 <= dist <= self.max_distance:
        out[idx] = z0 - dist
    return out
