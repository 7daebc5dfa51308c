"""Synthetic elevation maps ``[B, H, W]`` in the planner's map layout, and the staircase
height profile every staircase in FastStair is built from.

Used by the planner's tests, benchmark and figure, where a staircase with known treads is
the ground truth to hold the planner's choices against, and by the sim2sim scenes.
"""

from __future__ import annotations

import numpy as np
import torch

from faststair.utils.grid import MapGrid, cell_centers, map_shape


def staircase_height(x, *, rise: float, tread: float, first_edge, steps: int | None = None):
  """Height of a staircase ascending along +x, at x (a torch tensor, numpy array or float).

  The ground (height 0) ends at the first riser, x = `first_edge`; step n >= 1 spans
  [edge + (n-1) tread, edge + n tread) at height n rise:

    h(x) = rise * clip(floor((x - edge) / tread) + 1, 0, steps),

  unbounded above without `steps`, flat at the top past the last of `steps` risers. A negative
  `rise` descends. Torch in, torch out (its dtype, broadcasting `first_edge`); anything else is
  computed in float64 numpy. `floor` of the rounded quotient, not ``//``: Python's and torch's
  float floor division take the exact quotient, a hair under an integer when the tread is
  not a binary fraction (1 // 0.1 = 9.0, floor(1 / 0.1) = 10), and would move risers.
  """
  if isinstance(x, torch.Tensor):
    n = torch.clamp(torch.floor((x - first_edge) / tread) + 1.0, min=0.0, max=steps)
  else:
    n = np.clip(np.floor((np.asarray(x, dtype=np.float64) - first_edge) / tread) + 1.0, 0.0, steps)
  return rise * n


def stair_heights(
  cfg: MapGrid,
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
  h = staircase_height(x[None, :], rise=rise, tread=tread, first_edge=edge)  # [B or 1, H]
  h = h[:, :, None].expand(-1, -1, map_shape(cfg)[1])
  return h.expand(num_envs, -1, -1).contiguous()


def rough_heights(
  cfg: MapGrid,
  num_envs: int,
  *,
  amplitude: float = 0.05,
  generator: torch.Generator | None = None,
  device: torch.device | str | None = None,
) -> torch.Tensor:
  """Uniform random heights in [-amplitude, amplitude] per cell ``[B, H, W]``."""
  h = torch.rand((num_envs, *map_shape(cfg)), generator=generator)
  return ((2.0 * h - 1.0) * amplitude).to(device)
