"""`faststair plot planner` draws the walk it plans, and that walk keeps the feet on treads."""

import numpy as np
import torch

from faststair.planner import PlannerCfg
from faststair.viz.planner import PlotPlannerArgs, walk_stairs, world_heights


def test_walk_keeps_every_foot_on_one_tread():
  cfg = PlannerCfg()
  args = PlotPlannerArgs(steps=10, speed=0.8, rise=0.17, tread=0.30)
  walk = walk_stairs(cfg, args)
  assert all(s.valid for s in walk)
  half = cfg.foot_size[0] / 2
  for s in walk:
    toe_heel = world_heights(args, torch.tensor([s.target_w[0] - half, s.target_w[0] + half]))
    assert toe_heel[0] == toe_heel[1], f"foot at x={s.target_w[0]:.3f} straddles an edge"
  # It climbs: the last foothold is several treads up, and feet alternate sides.
  assert walk[-1].target_w[0] > args.first_edge + 5 * args.tread
  sides = np.sign([s.target_w[1] for s in walk])
  assert (sides[1:] != sides[:-1]).all()


def test_plot_writes_a_png(tmp_path, figure):
  out = PlotPlannerArgs(out=tmp_path / "fig" / "planner.png", steps=4).run()
  # 11 x 8 in at 110 dpi: two maps filling their panels, left (red) and right (cyan) feet.
  px = figure(out, size=(1210, 880), colours=("tab:red", "tab:cyan"))
  assert px.ink() > 0.2
