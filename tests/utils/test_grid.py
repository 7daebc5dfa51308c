"""The map grid's geometry by hand: the 37 x 25 planner layout at 5 cm."""

from dataclasses import dataclass

import torch

from faststair.planner import PlannerCfg
from faststair.utils.grid import cell_centers, cell_coords, cell_index, centre_cell, map_shape


@dataclass(frozen=True)
class Grid:
  resolution: float = 0.1
  map_size: tuple[float, float] = (0.4, 0.2)


def test_shape_centres_and_the_cell_under_the_base():
  cfg = PlannerCfg()
  # round(1.8 / 0.05) + 1 = 37 rows, round(1.2 / 0.05) + 1 = 25 columns; the middle (18, 12).
  assert map_shape(cfg) == cfg.map_shape == (37, 25)
  assert centre_cell(cfg) == (18, 12)
  x, y = cell_centers(cfg)
  assert x.shape == (37,) and y.shape == (25,)
  # Row 0 at x = (0 - 18) 0.05 = -0.9, row 36 at +0.9; column 0 at y = -12 * 0.05 = -0.6.
  torch.testing.assert_close(x[[0, 18, 36]], torch.tensor([-0.9, 0.0, 0.9]))
  torch.testing.assert_close(y[[0, 12, 24]], torch.tensor([-0.6, 0.0, 0.6]))


def test_any_grid_object_works():
  # 0.4 m x 0.2 m at 10 cm: 5 x 3 cells, centres at x in {-0.2, ..., 0.2}, y in {-0.1, 0, 0.1}.
  g = Grid()
  assert map_shape(g) == (5, 3) and centre_cell(g) == (2, 1)
  x, y = cell_centers(g)
  torch.testing.assert_close(x, torch.tensor([-0.2, -0.1, 0.0, 0.1, 0.2]))
  torch.testing.assert_close(y, torch.tensor([-0.1, 0.0, 0.1]))


def test_cell_index_rounds_clamps_and_inverts_cell_coords():
  cfg = PlannerCfg()
  # x = 0.8 m: 0.8 / 0.05 + 18 = 34; y = -0.13 m: -2.6 + 12 = 9.4 -> 9.
  i, j = cell_index(cfg, torch.tensor([[0.8, -0.13], [5.0, -5.0]]))
  assert i.tolist() == [34, 36] and j.tolist() == [9, 0]
  # Unclamped, a point 5 m ahead gets the row it would have on a larger grid: 100 + 18.
  i, j = cell_index(cfg, torch.tensor([5.0, -5.0]), clamp=False)
  assert (int(i), int(j)) == (118, -88)
  ii, jj = torch.arange(-3, 40), torch.arange(-3, 28)
  x, y = cell_coords(cfg, ii, jj, torch.float64)
  assert x.dtype == torch.float64
  back_i, _ = cell_index(cfg, torch.stack((x, torch.zeros_like(x)), -1), clamp=False)
  _, back_j = cell_index(cfg, torch.stack((torch.zeros_like(y), y), -1), clamp=False)
  assert torch.equal(back_i, ii) and torch.equal(back_j, jj)
