"""The robot-centred map grid: its shape, its cell centres and the cell of a point.

The map frame (`_yaw` in the rest of FastStair) has its origin under the robot base, x along
the base heading and y to its left. A grid of cell size ``res`` spanning ``map_size = (sx, sy)``
has ``H = round(sx / res) + 1`` rows along x and ``W = round(sy / res) + 1`` columns along y;
cell ``(i, j)`` is centred at ``x = (i - (H-1)/2) res``, ``y = (j - (W-1)/2) res``, so with odd
H and W the middle cell sits under the base.

Any object with ``resolution`` and ``map_size`` is a grid (`MapGrid`): the planner's
`PlannerCfg` is the one the package passes around. This module sits under the planner and the
terrain so that both, and everything above them, index the map one way.
"""

from __future__ import annotations

from typing import Protocol

import torch


class MapGrid(Protocol):
  """What the grid functions read: the cell size and the map's extent."""

  @property
  def resolution(self) -> float:
    """Cell size [m]."""
    ...

  @property
  def map_size(self) -> tuple[float, float]:
    """Map extent (x forward, y left) [m], centred under the base."""
    ...


def map_shape(grid: MapGrid) -> tuple[int, int]:
  """(H, W): cells along x and y, ``round(size / res) + 1`` (37 x 25 for 1.8 m x 1.2 m at 5 cm)."""
  return tuple(round(s / grid.resolution) + 1 for s in grid.map_size)  # type: ignore[return-value]


def cell_coords(
  grid: MapGrid, i: torch.Tensor, j: torch.Tensor, dtype: torch.dtype = torch.float32
) -> tuple[torch.Tensor, torch.Tensor]:
  """Map-frame centre (x, y) of cells (i, j) (integer tensors of any shape, also off the map):
  ``x = (i - (H-1)/2) res``, ``y = (j - (W-1)/2) res``, in `dtype`."""
  h, w = map_shape(grid)
  res = grid.resolution
  return (i.to(dtype) - (h - 1) / 2) * res, (j.to(dtype) - (w - 1) / 2) * res


def cell_centers(
  grid: MapGrid, device: torch.device | str | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
  """Map-frame coordinates of the cell centres: x ``[H]`` (row i), y ``[W]`` (column j)."""
  h, w = map_shape(grid)
  return cell_coords(grid, torch.arange(h, device=device), torch.arange(w, device=device))


def cell_index(
  grid: MapGrid, xy: torch.Tensor, *, clamp: bool = True
) -> tuple[torch.Tensor, torch.Tensor]:
  """Nearest map cell (i, j) of map-frame points ``[..., 2]``: ``i = round(x / res + (H-1)/2)``,
  j likewise (ties to even). Clamped into the map unless `clamp` is False (then a point off
  the map gets the index it would have on a larger grid, for windows that overhang the map)."""
  h, w = map_shape(grid)
  i = torch.round(xy[..., 0] / grid.resolution + (h - 1) / 2).long()
  j = torch.round(xy[..., 1] / grid.resolution + (w - 1) / 2).long()
  if clamp:
    i, j = i.clamp(0, h - 1), j.clamp(0, w - 1)
  return i, j


def centre_cell(grid: MapGrid) -> tuple[int, int]:
  """The cell (i, j) under the base, nearest the map-frame origin ((18, 12) on 37 x 25)."""
  i, j = cell_index(grid, torch.zeros(2))
  return int(i), int(j)
