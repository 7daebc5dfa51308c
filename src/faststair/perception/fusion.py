"""Depth points to the planner's robot-centred, yaw-aligned elevation map, fused over frames.

Each environment keeps a world-aligned memory grid (default 4 m x 4 m at the map's 5 cm)
that re-centres on the robot by whole cells as it moves. Every frame, the points that fall in
a cell are reduced to the median height of the `central` (3) points nearest the cell's centre:
a median, so one noisy or flying pixel does not move the cell, and of central points, so a
cell whose area straddles a riser reads the surface at its centre, as the planner's map
(sampled at cell centres) means it. The result replaces the cell's memory and is stamped with
the time. Cells that left the
camera's view (under and behind the robot) keep their last value until it is older than
`max_age_s`, then read NaN again; never-seen cells are NaN (the planner ignores them). The
robot-centred map is read from the memory at the planner's cell centres, rotated by the yaw.
"""

from __future__ import annotations

import math

import torch

from faststair.planner import PlannerCfg, cell_centers
from faststair.utils.frames import yaw_to_world_xy


class DepthMapFusion:
  """Batched over environments; one `update` per control step."""

  def __init__(
    self,
    cfg: PlannerCfg,
    num_envs: int,
    *,
    memory_size: float = 4.0,
    max_age_s: float = 2.0,
    central: int = 3,
    memory_resolution: float | None = None,
    device=None,
  ):
    if central < 1:
      raise ValueError(f"DepthMapFusion: central must be >= 1, got {central}")
    self.central = central
    """Points per cell (the nearest its centre) whose median height the cell takes."""
    self.cfg = cfg
    self.res = memory_resolution or cfg.resolution
    """Memory cell size [m], the map's by default. The robot-centred map is read from the
    nearest memory cell, up to half a cell off its centre as the robot moves and turns; a finer
    memory halves that but leaves holes where the D435i's pixels (~4 cm apart on a tread 1.5 m
    ahead) miss its cells."""
    self.n = 2 * round(memory_size / (2 * self.res)) + 1
    """Memory cells per side (odd: the robot's cell in the middle)."""
    self.max_age_s = max_age_s
    """Seconds a cell is remembered after it was last seen (2 s covers ~2 strides at run
    speed: long enough for the cells under and behind the feet, short enough that a moved
    obstacle does not haunt the map)."""
    self.heights = torch.full((num_envs, self.n, self.n), torch.nan, device=device)
    self.stamp = torch.full((num_envs, self.n, self.n), -math.inf, device=device)
    self.origin = torch.zeros(num_envs, 2, dtype=torch.long, device=device)
    """World cell index of memory cell (0, 0) ``[B, 2]``."""
    x, y = cell_centers(cfg, device)
    self._grid = torch.stack(torch.meshgrid(x, y, indexing="ij"), -1)  # [H, W, 2]
    self._initialised = torch.zeros(num_envs, dtype=torch.bool, device=device)

  def reset(self, env_ids: torch.Tensor) -> None:
    self.heights[env_ids] = torch.nan
    self.stamp[env_ids] = -math.inf
    self._initialised[env_ids] = False

  def _recentre(self, base_xy: torch.Tensor) -> None:
    want = torch.floor(base_xy / self.res + 0.5).long() - self.n // 2
    shift = want - self.origin
    shift = torch.where(self._initialised[:, None], shift, torch.zeros_like(shift))
    if bool((shift != 0).any()):
      idx = torch.arange(self.n, device=self.heights.device)
      ii = idx[None, :] + shift[:, :1]  # [B, n] old row of each new row
      jj = idx[None, :] + shift[:, 1:]
      inside = ((ii >= 0) & (ii < self.n))[:, :, None] & ((jj >= 0) & (jj < self.n))[:, None, :]
      flat = (
        ii.clamp(0, self.n - 1)[:, :, None] * self.n + jj.clamp(0, self.n - 1)[:, None, :]
      ).reshape(len(shift), -1)
      for name in ("heights", "stamp"):
        buf = getattr(self, name)
        moved = buf.reshape(len(shift), -1).gather(1, flat).reshape(buf.shape)
        empty = torch.nan if name == "heights" else -math.inf
        setattr(self, name, torch.where(inside, moved, torch.full_like(moved, empty)))
    self.origin = want
    self._initialised[:] = True

  def update(
    self,
    points_w: torch.Tensor,
    valid: torch.Tensor,
    base_pos_w: torch.Tensor,
    yaw: torch.Tensor,
    time: float,
  ) -> torch.Tensor:
    """Fuse one frame and return the map ``[B, H, W]`` (world heights, NaN = unknown).

    Args:
      points_w: ``[B, N, 3]`` world points; valid: ``[B, N]``; base_pos_w: ``[B, 3]``;
      yaw: ``[B]``; time: the frame's time [s].
    """
    b, n = valid.shape
    self._recentre(base_pos_w[:, :2])
    cell = torch.floor(points_w[..., :2] / self.res + 0.5).long() - self.origin[:, None, :]
    inside = valid & (cell >= 0).all(-1) & (cell < self.n).all(-1)
    env = torch.arange(b, device=valid.device)[:, None].expand(b, n)
    key = (env * self.n + cell[..., 0]) * self.n + cell[..., 1]
    # Offset of each point from its cell's centre: the reduction prefers central points.
    offset = points_w[..., :2] / self.res - torch.floor(points_w[..., :2] / self.res + 0.5)
    key, z, d2 = key[inside], points_w[..., 2][inside], offset.square().sum(-1)[inside]
    if key.numel():
      # Per cell, the `central` points nearest its centre, and of those the median height:
      # order by distance, then (stably) by cell, so each cell's run starts with its nearest.
      order = torch.argsort(d2)
      key_sorted, order2 = torch.sort(key[order], stable=True)
      z_near = z[order][order2]
      cells, counts = torch.unique_consecutive(key_sorted, return_counts=True)
      starts = torch.cumsum(counts, 0) - counts
      k = counts.clamp(max=self.central)
      picks = starts[:, None] + torch.arange(self.central, device=z.device)[None]
      vals = z_near[picks.clamp(max=len(z_near) - 1)]
      vals = torch.where(
        torch.arange(self.central, device=z.device)[None] < k[:, None], vals, torch.nan
      )
      self.heights.view(-1)[cells] = torch.nanmedian(vals, dim=1).values
      self.stamp.view(-1)[cells] = time
    stale = (time - self.stamp) > self.max_age_s
    self.heights = torch.where(stale, torch.full_like(self.heights, torch.nan), self.heights)
    return self.robot_map(base_pos_w, yaw)

  def robot_map(self, base_pos_w: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """The memory read at the planner's yaw-aligned cell centres around the base ``[B, H, W]``."""
    # Each cell centre [H, W, 2] turned by the env's yaw and set on its base: world [B, H, W, 2].
    cell_w = base_pos_w[:, None, None, :2] + yaw_to_world_xy(self._grid, yaw[:, None, None])
    i = torch.floor(cell_w[..., 0] / self.res + 0.5).long() - self.origin[:, None, None, 0]
    j = torch.floor(cell_w[..., 1] / self.res + 0.5).long() - self.origin[:, None, None, 1]
    inside = (i >= 0) & (i < self.n) & (j >= 0) & (j < self.n)
    flat = (i.clamp(0, self.n - 1) * self.n + j.clamp(0, self.n - 1)).reshape(len(yaw), -1)
    out = self.heights.reshape(len(yaw), -1).gather(1, flat).reshape(i.shape)
    return torch.where(inside, out, torch.full_like(out, torch.nan))
