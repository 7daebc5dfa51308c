"""The planner tests' fixtures: random gait states and the slow, loop-based reference planner
the batched one is held against."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest
import torch

from faststair.planner import PlannerCfg, PlannerInputs, cell_index


def env_numpy(s: PlannerInputs, b: int) -> dict:
  """Environment b of a batch as float64 numpy values, for the reference."""
  out = {
    f.name: getattr(s, f.name)[b].double().numpy() for f in fields(s) if f.name != "swing_left"
  }
  out["swing_left"] = bool(s.swing_left[b])
  return out


@pytest.fixture
def cfg() -> PlannerCfg:
  return PlannerCfg()


@pytest.fixture
def rng() -> torch.Generator:
  return torch.Generator().manual_seed(1234)


def random_state(cfg: PlannerCfg, heights: torch.Tensor, gen: torch.Generator) -> PlannerInputs:
  """Random but plausible gait states: stance near a foot position, DCM ahead of it."""
  b = heights.shape[0]

  def u(lo, hi, *shape):
    return lo + (hi - lo) * torch.rand(*shape, generator=gen)

  swing_left = torch.rand(b, generator=gen) < 0.5
  side = torch.where(swing_left, -1.0, 1.0)  # the stance foot is the other one
  stance = torch.stack((u(-0.15, 0.15, b), side * cfg.step_width / 2 + u(-0.03, 0.03, b)), -1)
  T = u(0.33, 0.5, b)
  t = T * u(0.0, 1.0, b)
  v_cmd = torch.stack((u(-0.3, 1.6, b), u(-0.3, 0.3, b)), -1)
  xi = stance + torch.stack((u(-0.05, 0.15, b), -side * u(0.0, 0.08, b)), -1)
  k = u(-1.0, 1.0, b)
  return PlannerInputs(heights, xi, stance, t, T, k, v_cmd, swing_left)


def reference_plan(cfg: PlannerCfg, s: dict) -> tuple[float, tuple[int, int] | None, np.ndarray]:
  """Loops over every cell, in float64: (min cost, argmin cell or None, steepness map).

  Written from the paper's formulas, independently of the package: the original sigma with
  its division by k, explicit per-cell Sobel and foot averaging, a literal candidate loop.
  """
  h = s["heights"]
  H, W = h.shape
  res = cfg.resolution
  obs = np.isfinite(h)
  filled = h.copy()
  finite_mean = h[obs].mean() if obs.any() else 0.0
  for i in range(H):
    for j in range(W):
      if obs[i, j]:
        continue
      vals = [
        h[a, b]
        for a in range(i - 1, i + 2)
        for b in range(j - 1, j + 2)
        if 0 <= a < H and 0 <= b < W and obs[a, b]
      ]
      filled[i, j] = np.mean(vals) if vals else finite_mean

  def hc(a, b):
    return filled[min(max(a, 0), H - 1), min(max(b, 0), W - 1)]

  slope = np.zeros((H, W))
  for i in range(H):
    for j in range(W):
      w = (1.0, 2.0, 1.0)
      gx = sum(w[d + 1] * (hc(i + 1, j + d) - hc(i - 1, j + d)) for d in (-1, 0, 1))
      gy = sum(w[d + 1] * (hc(i + d, j + 1) - hc(i + d, j - 1)) for d in (-1, 0, 1))
      slope[i, j] = math.hypot(gx, gy) / (8 * res)
  fx, fy = (n // 2 for n in cfg.foot_kernel)
  steep = np.zeros((H, W))
  for i in range(H):
    for j in range(W):
      steep[i, j] = slope[max(i - fx, 0) : i + fx + 1, max(j - fy, 0) : j + fy + 1].mean()

  g, z0 = cfg.gravity, cfg.z0
  k, t, T = float(s["k"]), float(s["t"]), float(s["T"])

  def sig(tau):
    if k == 0.0:
      return tau * math.sqrt(g / z0)
    return 2 * math.sqrt(g) * (math.sqrt(k * tau + z0) - math.sqrt(z0)) / k

  sign = 1.0 if s["swing_left"] else -1.0
  vx, vy = s["v_cmd"]
  n = np.array([vx * T, vy * T + sign * cfg.step_width])
  e = math.exp(sig(T))
  b_nom = np.array([vx * T / (e - 1), vy * T / (e - 1) - sign * cfg.pelvis_width / (1 + e)])
  c = (s["xi"] - s["stance"]) * math.exp(sig(T) - sig(t))
  target = s["stance"] + n
  ci = int(np.round(target[0] / res + (H - 1) / 2))
  cj = int(np.round(target[1] / res + (W - 1) / 2))
  hx, hy = cfg.window_half_cells
  a1, a2, a3 = cfg.alpha
  best, arg = math.inf, None
  for i in range(ci - hx, ci + hx + 1):
    for j in range(cj - hy, cj + hy + 1):
      if not (0 <= i < H and 0 <= j < W and obs[i, j]):
        continue
      u = np.array([(i - (H - 1) / 2) * res, (j - (W - 1) / 2) * res]) - s["stance"]
      b = c - u
      cost = a1 * np.sum((u - n) ** 2) + a2 * np.sum((b - b_nom) ** 2) + a3 * steep[i, j]
      if cost < best:
        best, arg = cost, (i, j)
  return best, arg, steep


def cell_of(cfg: PlannerCfg, xy: torch.Tensor) -> tuple[int, int]:
  """Map cell (i, j) whose centre is at the map-frame point `xy` ``[2]`` (not clamped)."""
  i, j = cell_index(cfg, xy, clamp=False)
  return int(i), int(j)


@pytest.fixture
def make_state():
  """`random_state(cfg, heights, gen) -> PlannerInputs`."""
  return random_state


@pytest.fixture
def as_numpy():
  """`env_numpy(inputs, b) -> dict`: one environment for the reference."""
  return env_numpy


@pytest.fixture
def reference():
  """`reference_plan(cfg, env_dict) -> (min cost, cell, steepness)`."""
  return reference_plan


@pytest.fixture
def cell():
  """`cell_of(cfg, xy) -> (i, j)`."""
  return cell_of
