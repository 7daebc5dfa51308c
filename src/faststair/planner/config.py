"""Planner configuration; the elevation-map grid it lays out is `faststair.utils.grid`.

The map frame (`_yaw` in the rest of FastStair) has its origin under the robot base,
x along the base heading and y to its left. Cell ``(i, j)`` of a ``[H, W]`` map lies
at ``x = (i - (H-1)/2) * res``, ``y = (j - (W-1)/2) * res``. A `PlannerCfg` is a
`faststair.utils.grid.MapGrid` (its `resolution` and `map_size`); the grid functions
`cell_centers`, `cell_index`, `cell_coords` and `centre_cell` are re-exported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from faststair.utils import grid
from faststair.utils.grid import cell_centers, cell_coords, cell_index, centre_cell

__all__ = [
  "PlannerCfg",
  "cell_centers",
  "cell_coords",
  "cell_index",
  "centre_cell",
  "height_at",
]


@dataclass(kw_only=True, frozen=True)
class PlannerCfg:
  """Parameters of the DCM foothold search (paper Sec. III-A). Defaults fit the Unitree G1."""

  resolution: float = 0.05
  """Elevation-map cell size [m] (paper: 5 cm)."""
  map_size: tuple[float, float] = (1.8, 1.2)
  """Map extent (x forward, y left) [m] (paper: 1.8 m x 1.2 m), centred under the base."""
  window: tuple[float, float] = (0.6, 0.6)
  """Search window (x, y) [m] centred on the nominal target (paper: 0.6 m x 0.6 m)."""
  alpha: tuple[float, float, float] = (1.0, 10.0, 3.0)
  """Cost weights (a1, a2, a3) of Eq. (2): step deviation [1/m^2], DCM offset [1/m^2],
  steepness [-]. The search is a stable step controller only if a1 e^sigma(T) < a1 + a2
  (an offset error e grows by a1 e^sigma(T) / (a1 + a2) per step, see `offset_error_gain`);
  a2 = 10 a1 keeps that below 1 for swings up to ~0.55 s at the G1's z0. a3 = 3 makes a foot
  that covers one edge row of a 17 cm stair (S ~ 0.34) cost as much as a 0.3 m shift."""
  z0: float = 0.67
  """Nominal CoM height above the stance foot [m] (G1 knees-bent keyframe: 0.672 m)."""
  step_width: float = 0.24
  """Nominal lateral distance between the feet, l in W_nom = v_y T +/- l [m] (G1: 0.237 m)."""
  pelvis_width: float = 0.24
  """l_p in b_nom [m]. The two-step periodic gait of b_nom is the one of W_nom only when
  l_p = l, which is the default; keep them equal unless you know why not."""
  foot_size: tuple[float, float] = (0.20, 0.07)
  """Foot sole (length along x, width along y) [m] (G1 sole capsules: ~0.19 m x 0.07 m);
  the steepness is averaged over a kernel of this size (odd number of cells)."""
  gravity: float = 9.81
  """Gravitational acceleration [m/s^2]."""
  compile: bool = False
  """Run the search through ``torch.compile`` (fuses it into a few kernels: ~5x faster on a
  CPU at 4096 maps, fewer launches on a GPU). The first call per process compiles (~20 s
  on a 2-core CPU, less with the on-disk cache). Results are the same either way."""

  def __post_init__(self) -> None:
    if not (math.isfinite(self.resolution) and self.resolution > 0):
      raise ValueError(f"PlannerCfg.resolution must be > 0, got {self.resolution}")
    for name in ("map_size", "window", "foot_size"):
      val = getattr(self, name)
      if len(val) != 2 or not all(math.isfinite(v) and v > 0 for v in val):
        raise ValueError(f"PlannerCfg.{name} must be two positive lengths, got {val}")
    if any(w > m for w, m in zip(self.window, self.map_size, strict=True)):
      raise ValueError(
        f"PlannerCfg.window {self.window} is larger than PlannerCfg.map_size {self.map_size}"
      )
    if any(f > m for f, m in zip(self.foot_size, self.map_size, strict=True)):
      raise ValueError(
        f"PlannerCfg.foot_size {self.foot_size} is larger than PlannerCfg.map_size {self.map_size}"
      )
    if len(self.alpha) != 3 or not all(math.isfinite(a) and a >= 0 for a in self.alpha):
      raise ValueError(f"PlannerCfg.alpha must be three weights >= 0, got {self.alpha}")
    if self.alpha[0] + self.alpha[1] <= 0:
      raise ValueError(f"PlannerCfg.alpha needs a1 + a2 > 0, got {self.alpha}")
    for name in ("z0", "gravity"):
      val = getattr(self, name)
      if not (math.isfinite(val) and val > 0):
        raise ValueError(f"PlannerCfg.{name} must be > 0, got {val}")
    for name in ("step_width", "pelvis_width"):
      val = getattr(self, name)
      if not (math.isfinite(val) and val >= 0):
        raise ValueError(f"PlannerCfg.{name} must be >= 0, got {val}")

  @property
  def map_shape(self) -> tuple[int, int]:
    """(H, W): cells along x and y, ``round(size / res) + 1`` (37 x 25 by default)."""
    return grid.map_shape(self)

  @property
  def window_half_cells(self) -> tuple[int, int]:
    """Half-extent of the search window in cells (6, 6 by default: 13 x 13 candidates)."""
    return tuple(round(w / (2 * self.resolution)) for w in self.window)  # type: ignore[return-value]

  @property
  def foot_kernel(self) -> tuple[int, int]:
    """Odd kernel size (cells along x, y) of the foot-sized steepness aggregation (5 x 3)."""
    return tuple(2 * round(f / (2 * self.resolution)) + 1 for f in self.foot_size)  # type: ignore[return-value]


def height_at(cfg: PlannerCfg, heights: torch.Tensor, xy: torch.Tensor) -> torch.Tensor:
  """Map height ``[B]`` at the cell nearest each map-frame point ``[B, 2]`` (NaN if unobserved)."""
  i, j = cell_index(cfg, xy)
  flat = (i * cfg.map_shape[1] + j)[:, None]
  return heights.reshape(heights.shape[0], -1).gather(1, flat).squeeze(1)
