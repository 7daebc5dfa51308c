"""Synthetic elevation maps ``[B, H, W]`` in the planner's map layout.

Used by the planner's tests, benchmark and figure, where a staircase with known treads is
the ground truth to hold the planner's choices against.
"""

from __future__ import annotations

import torch

from faststair.planner.config import PlannerCfg, cell_centers


def stair_heights(
  cfg: PlannerCfg,
  num_envs: int,
  *,
  rise: float = 0.17,
  tread: float = 0.30,
  first_edge: float | torch.Tensor = 0.15,
  device: torch.device | str | None = None,
) -> torch.Tensor:
  """A staircase ascending along +x of the map frame ``[B, H, W]``.

  The ground (height 0) ends at the first riser, x = `first_edge` (a float or a ``[B]``
  tensor of per-map offsets); step n >= 1 spans [edge + (n-1) tread, edge + n tread) at
  height n * rise. A negative `rise` gives a descending staircase.
  """
  if tread <= 0:
    raise ValueError(f"stair_heights: tread must be > 0, got {tread}")
  x, _ = cell_centers(cfg, device)
  edge = torch.as_tensor(first_edge, dtype=torch.float32, device=device).reshape(-1, 1)
  steps = torch.clamp(torch.floor((x[None, :] - edge) / tread) + 1.0, min=0.0)  # [B or 1, H]
  h = (rise * steps)[:, :, None].expand(-1, -1, cfg.map_shape[1])
  return h.expand(num_envs, -1, -1).contiguous()


def rough_heights(
  cfg: PlannerCfg,
  num_envs: int,
  *,
  amplitude: float = 0.05,
  generator: torch.Generator | None = None,
  device: torch.device | str | None = None,
) -> torch.Tensor:
  """Uniform random heights in [-amplitude, amplitude] per cell ``[B, H, W]``."""
  h = torch.rand((num_envs, *cfg.map_shape), generator=generator)
  return ((2.0 * h - 1.0) * amplitude).to(device)
