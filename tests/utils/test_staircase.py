"""The one staircase profile, by hand, in torch, numpy and floats."""

import numpy as np
import pytest
import torch

from faststair.planner import PlannerCfg
from faststair.terrain import stair_heights, staircase_height


def test_heights_by_hand():
  # Edge 0.15, tread 0.30, rise 0.17: x < 0.15 ground; [0.15, 0.45) one rise; 1.0 is in
  # step floor((1.0 - 0.15) / 0.3) + 1 = 3, at 0.51 (points off the risers: a float32 x on
  # one may land either side).
  x = [0.1, 0.16, 0.44, 0.46, 1.0]
  want = [0.0, 0.17, 0.17, 0.34, 0.51]
  kw = dict(rise=0.17, tread=0.30, first_edge=0.15)
  np.testing.assert_allclose(staircase_height(np.array(x), **kw), want, atol=1e-12)
  torch.testing.assert_close(staircase_height(torch.tensor(x), **kw), torch.tensor(want))
  assert staircase_height(1.0, **kw) == pytest.approx(0.51)
  # Capped at `steps` risers; a negative rise descends.
  assert staircase_height(1.0, **kw, steps=2) == pytest.approx(0.34)
  assert staircase_height(1.0, rise=-0.1, tread=0.3, first_edge=0.15) == pytest.approx(-0.3)


def test_floor_of_the_quotient_not_floor_division():
  # 1.0 // 0.1 is 9.0 in Python and torch; the riser at x = 1.0 belongs to step 10 + 1.
  assert staircase_height(1.0, rise=1.0, tread=0.1, first_edge=0.0) == 11.0
  x = torch.tensor([1.0], dtype=torch.float64)
  assert float(staircase_height(x, rise=1.0, tread=0.1, first_edge=0.0)) == 11.0


def test_stair_heights_is_the_profile_on_the_map():
  cfg = PlannerCfg()
  edges = torch.tensor([0.0, -0.2])
  h = stair_heights(cfg, 2, rise=0.17, tread=0.3, first_edge=edges)
  x = (torch.arange(37) - 18) * 0.05
  for b in range(2):
    want = staircase_height(x, rise=0.17, tread=0.3, first_edge=float(edges[b]))
    torch.testing.assert_close(h[b], want[:, None].expand(37, 25))
