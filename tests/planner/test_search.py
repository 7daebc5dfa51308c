"""The batched search against a loop reference, the continuous optimum and stair geometry."""

import math

import numpy as np
import pytest
import torch

from faststair.planner import PlannerCfg, plan_footholds, sigma, steepness_map
from faststair.planner.dcm import nominal_offset, nominal_step
from faststair.terrain import rough_heights, stair_heights


def continuous_optimum(cfg, s) -> torch.Tensor:
  """argmin of a1||u - n||^2 + a2||c - u - b_nom||^2 over the plane, by least squares [B, 2]."""
  a1, a2, _ = cfg.alpha
  s_T = sigma(s.T, s.k, cfg.z0, cfg.gravity)
  c = (s.xi - s.stance) * torch.exp(s_T - sigma(s.t, s.k, cfg.z0, cfg.gravity))[:, None]
  n = nominal_step(s.v_cmd, s.T, cfg.step_width, s.swing_left)
  b_nom = nominal_offset(s.v_cmd, s.T, s_T, cfg.pelvis_width, s.swing_left)
  out = []
  for b in range(s.xi.shape[0]):
    A = np.vstack([math.sqrt(a1) * np.eye(2), math.sqrt(a2) * np.eye(2)])
    y = np.concatenate(
      [math.sqrt(a1) * n[b].double().numpy(), math.sqrt(a2) * (c[b] - b_nom[b]).double().numpy()]
    )
    out.append(np.linalg.lstsq(A, y, rcond=None)[0])
  return torch.tensor(np.array(out), dtype=torch.float32) + s.stance


def in_window(cfg, s, point) -> torch.Tensor:
  n = nominal_step(s.v_cmd, s.T, cfg.step_width, s.swing_left)
  half = torch.tensor(cfg.window) / 2 - cfg.resolution
  return ((point - (s.stance + n)).abs() < half).all(-1)


def with_holes(heights, gen, frac=0.1):
  h = heights.clone()
  h[torch.rand(h.shape, generator=gen) < frac] = torch.nan
  return h


@pytest.mark.parametrize("terrain", ["rough", "stairs", "stairs_down", "holes"])
def test_matches_loop_reference(cfg, rng, make_state, reference, as_numpy, terrain):
  b = 8
  edges = 0.3 * torch.rand(b, generator=rng)
  heights = {
    "rough": lambda: rough_heights(cfg, b, amplitude=0.06, generator=rng),
    "stairs": lambda: stair_heights(cfg, b, first_edge=edges),
    "stairs_down": lambda: stair_heights(cfg, b, rise=-0.15, tread=0.27, first_edge=edges),
    "holes": lambda: with_holes(stair_heights(cfg, b, first_edge=edges), rng),
  }[terrain]()
  s = make_state(cfg, heights, rng)
  out = plan_footholds(cfg, s)
  for e in range(b):
    ref_cost, ref_cell, ref_steep = reference(cfg, as_numpy(s, e))
    assert ref_cell is not None and bool(out.valid[e])
    assert out.cost[e].item() == pytest.approx(ref_cost, rel=1e-4, abs=1e-5)
    np.testing.assert_allclose(
      steepness_map(cfg, heights[e : e + 1])[0].numpy(), ref_steep, atol=1e-5
    )


def test_flat_ground_lands_within_a_cell_of_the_continuous_optimum(cfg, rng, make_state):
  s = make_state(cfg, torch.zeros(256, *cfg.map_shape), rng)
  out = plan_footholds(cfg, s)
  u_star = continuous_optimum(cfg, s)
  inside = in_window(cfg, s, u_star)
  assert inside.sum() > 100  # most random states have their optimum inside the window
  err = (out.xy - u_star)[inside].abs()
  assert err.max() <= cfg.resolution / 2 + 1e-5
  # Where the optimum lies outside the window the search stops at the window's border.
  outside = ~inside
  n = nominal_step(s.v_cmd, s.T, cfg.step_width, s.swing_left)
  assert ((out.xy - (s.stance + n))[outside].abs() <= cfg.window[0] / 2 + cfg.resolution).all()


def test_stairs_keep_the_whole_foot_on_one_tread(cfg, rng, make_state, cell):
  b = 512
  tread, rise = 0.30, 0.17
  edges = -0.3 + 0.3 * torch.rand(b, generator=rng)
  heights = stair_heights(cfg, b, rise=rise, tread=tread, first_edge=edges)
  s = make_state(cfg, heights, rng)
  s.v_cmd[:, 0] = 0.3 + 1.0 * torch.rand(b, generator=rng)
  out = plan_footholds(cfg, s)
  inside = in_window(cfg, s, continuous_optimum(cfg, s))
  assert inside.sum() > 100
  fx, fy = (n // 2 for n in cfg.foot_kernel)
  H, W = cfg.map_shape
  for e in torch.nonzero(inside).flatten().tolist():
    i, j = cell(cfg, out.xy[e])
    foot = heights[e, max(i - fx, 0) : i + fx + 1, max(j - fy, 0) : j + fy + 1]
    assert foot.max() - foot.min() < 1e-6, f"env {e}: foot at cell {(i, j)} straddles an edge"
  # And the targets concentrate near tread centres (uniform placement would average tread/4).
  x_from_edge = torch.remainder(out.xy[inside, 0] - edges[inside], tread)
  assert (x_from_edge - tread / 2).abs().mean() < tread / 8


def test_unobserved_cells_are_never_chosen_nor_poison_their_neighbours(cfg, rng, make_state, cell):
  b = 64
  heights = torch.zeros(b, *cfg.map_shape)
  s = make_state(cfg, heights, rng)
  first = plan_footholds(cfg, s)
  # Blank out a 3x3 hole around every first choice; the planner must move off the hole.
  for e in range(b):
    i, j = cell(cfg, first.xy[e])
    heights[e, max(i - 1, 0) : i + 2, max(j - 1, 0) : j + 2] = torch.nan if e % 2 else torch.inf
  second = plan_footholds(cfg, s)
  assert second.valid.all() and torch.isfinite(second.cost).all() and torch.isfinite(second.z).all()
  for e in range(b):
    i, j = cell(cfg, second.xy[e])
    assert torch.isfinite(heights[e, i, j])
  # A hole in flat ground invents no edge: steepness is finite and 0 everywhere.
  steep = steepness_map(cfg, heights)
  assert torch.isfinite(steep).all() and steep.abs().max() < 1e-6


def test_no_usable_candidate_gives_the_nominal_target_flagged_invalid(cfg, rng, make_state):
  heights = torch.zeros(4, *cfg.map_shape)
  heights[0] = torch.nan
  s = make_state(cfg, heights, rng)
  s.stance[1] = torch.tensor([5.0, 0.0])  # the window lies entirely off the map
  s.xi[1] = torch.tensor([5.1, 0.0])
  out = plan_footholds(cfg, s)
  n = nominal_step(s.v_cmd, s.T, cfg.step_width, s.swing_left)
  assert out.valid.tolist() == [False, False, True, True]
  torch.testing.assert_close(out.xy[:2], (s.stance + n)[:2])
  assert torch.isnan(out.z[:2]).all() and torch.isinf(out.cost[:2]).all()
  assert torch.isfinite(out.offset).all()


def test_outputs_are_consistent(cfg, rng, make_state, cell):
  heights = stair_heights(cfg, 32, first_edge=0.3 * torch.rand(32, generator=rng))
  s = make_state(cfg, heights, rng)
  out = plan_footholds(cfg, s)
  s_T = sigma(s.T, s.k, cfg.z0, cfg.gravity)
  c = (s.xi - s.stance) * torch.exp(s_T - sigma(s.t, s.k, cfg.z0, cfg.gravity))[:, None]
  torch.testing.assert_close(out.offset, c - (out.xy - s.stance))  # Eq. (3)
  for e in range(32):
    i, j = cell(cfg, out.xy[e])
    assert out.z[e] == heights[e, i, j]


def test_window_at_the_map_border_stays_on_the_map(cfg, rng, make_state):
  heights = rough_heights(cfg, 16, generator=rng)
  s = make_state(cfg, heights, rng)
  s.stance[:, 0] = 0.4  # nominal targets 0.73-0.9 m ahead: the window crosses the front edge
  s.xi[:, 0] = 0.5
  s.v_cmd[:, 0] = 1.0
  out = plan_footholds(cfg, s)
  n = nominal_step(s.v_cmd, s.T, cfg.step_width, s.swing_left)
  assert ((s.stance + n)[:, 0] + cfg.window[0] / 2 > cfg.map_size[0] / 2).all()
  assert out.valid.all()
  assert (out.xy[:, 0] <= cfg.map_size[0] / 2 + 1e-6).all()


def test_compiled_search_matches_eager(cfg, rng, make_state):
  heights = with_holes(stair_heights(cfg, 64, first_edge=0.3 * torch.rand(64, generator=rng)), rng)
  s = make_state(cfg, heights, rng)
  eager = plan_footholds(cfg, s)
  fast = plan_footholds(PlannerCfg(compile=True), s)
  torch.testing.assert_close(fast.xy, eager.xy)
  torch.testing.assert_close(fast.cost, eager.cost, rtol=1e-5, atol=1e-6)
  assert torch.equal(fast.valid, eager.valid)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_matches_cpu(cfg, rng, make_state):
  heights = stair_heights(cfg, 128, first_edge=0.3 * torch.rand(128, generator=rng))
  s = make_state(cfg, heights, rng)
  cpu = plan_footholds(cfg, s)
  gpu = plan_footholds(cfg, s.to("cuda"))
  torch.testing.assert_close(gpu.xy.cpu(), cpu.xy)
