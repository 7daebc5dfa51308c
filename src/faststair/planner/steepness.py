"""Steepness score S(u_T) of paper Sec. III-A-3: Sobel gradient, then foot-sized averaging.

Both steps are convolutions. They are written as shifted-slice sums (the 3x3 Sobel and the
foot box are separable) because that is several times faster than ``conv2d`` with one
channel on a CPU and just as fast on a GPU. The planner evaluates them only on the patch of
cells its search window needs; `steepness_map` evaluates them on the whole map. Both go
through `steepness_window`, so the two can never disagree.
"""

from __future__ import annotations

import torch

from faststair.planner.config import PlannerCfg


def fill_unobserved(heights: torch.Tensor, observed: torch.Tensor) -> torch.Tensor:
  """Replace unobserved cells ``[B, H, W]`` by the mean of their observed 3x3 neighbours.

  A cell with no observed neighbour takes its map's mean observed height, and a map with
  no observed cell at all becomes flat at 0. The fill only keeps the Sobel response of
  observed cells finite and free of invented edges; unobserved cells themselves are never
  candidates (see `plan_footholds`).
  """
  zero = torch.zeros((), dtype=heights.dtype, device=heights.device)
  obs = observed.to(heights.dtype)
  num = _box_sum(torch.where(observed, heights, zero), 1, 1)
  den = _box_sum(obs, 1, 1)
  n_obs = obs.sum(dim=(1, 2))
  map_mean = torch.where(observed, heights, zero).sum(dim=(1, 2)) / n_obs.clamp_min(1.0)
  local = torch.where(den > 0, num / den.clamp_min(1.0), map_mean[:, None, None])
  return torch.where(observed, heights, local)


def steepness_window(
  cfg: PlannerCfg,
  heights: torch.Tensor,
  row0: torch.Tensor,
  col0: torch.Tensor,
  size: tuple[int, int],
) -> torch.Tensor:
  """Steepness S on a window of each map: cells ``row0 + [0, n) x col0 + [0, m)`` ``[B, n, m]``.

  S at a cell is the mean of the Sobel slope |grad h| [m/m] over the foot-sized box centred
  there. The Sobel sees an edge-replicated map (neighbour indices are clamped into the map)
  and the mean counts in-map cells only, so a foot fully on a flat tread scores 0 and one
  that covers a stair edge scores ~ rise / (2 res) times the fraction of its rows on the
  edge. The window may reach outside the map (``row0`` ``[B]`` may be negative); S there is
  computed the same way and it is the caller's job to mask such cells. ``heights`` must be
  finite (see `fill_unobserved`).
  """
  num_envs, num_x, num_y = heights.shape
  n, m = size
  fx, fy = (k // 2 for k in cfg.foot_kernel)
  # Rows/cols the foot box needs (+-f) and the Sobel needs around those (+-1).
  pr = row0[:, None] + torch.arange(-fx - 1, n + fx + 1, device=row0.device)
  pc = col0[:, None] + torch.arange(-fy - 1, m + fy + 1, device=col0.device)
  flat = pr.clamp(0, num_x - 1)[:, :, None] * num_y + pc.clamp(0, num_y - 1)[:, None, :]
  patch = heights.reshape(num_envs, -1).gather(1, flat.reshape(num_envs, -1))
  patch = patch.reshape(num_envs, pr.shape[1], pc.shape[1])

  # Sobel = central difference along one axis, (1, 2, 1) smoothing along the other; the
  # kernels sum |w| = 8 over a two-cell baseline, so / (8 res) gives a slope. In-place ops:
  # on a CPU this kernel is memory-bound, so every avoided temporary counts.
  dx = patch[:, 2:, :] - patch[:, :-2, :]
  gx = torch.add(dx[:, :, :-2], dx[:, :, 2:]).add_(dx[:, :, 1:-1], alpha=2.0)
  dy = patch[:, :, 2:] - patch[:, :, :-2]
  gy = torch.add(dy[:, :-2, :], dy[:, 2:, :]).add_(dy[:, 1:-1, :], alpha=2.0)
  slope = gx.mul_(gx).addcmul_(gy, gy).sqrt_()

  # Foot box mean over in-map cells only; the in-map mask is separable (rows x cols).
  in_x = ((pr[:, 1:-1] >= 0) & (pr[:, 1:-1] < num_x)).to(heights.dtype)[:, :, None]
  in_y = ((pc[:, 1:-1] >= 0) & (pc[:, 1:-1] < num_y)).to(heights.dtype)[:, None, :]
  total = _valid_box_sum(slope.mul_(in_x).mul_(in_y), fx, fy)
  count = _valid_box_sum(in_x, fx, 0) * _valid_box_sum(in_y, 0, fy)
  return total.div_(count.mul_(8.0 * cfg.resolution))


def steepness_map(cfg: PlannerCfg, heights: torch.Tensor) -> torch.Tensor:
  """Steepness S over the whole map ``[B, H, W]`` (unobserved cells filled first)."""
  observed = torch.isfinite(heights)
  if not bool(observed.all()):
    heights = fill_unobserved(heights, observed)
  zero = torch.zeros(heights.shape[0], dtype=torch.long, device=heights.device)
  return steepness_window(cfg, heights, zero, zero, heights.shape[1:])


def _valid_box_sum(x: torch.Tensor, rx: int, ry: int) -> torch.Tensor:
  """Sum over a (2 rx + 1) x (2 ry + 1) box, keeping only positions where it fits."""
  nx, ny = x.shape[1] - 2 * rx, x.shape[2] - 2 * ry
  out = x[:, :nx, :].clone() if rx == 0 else torch.add(x[:, :nx, :], x[:, 1 : nx + 1, :])
  for d in range(2, 2 * rx + 1):
    out.add_(x[:, d : nx + d, :])
  if ry == 0:
    return out
  res = torch.add(out[:, :, :ny], out[:, :, 1 : ny + 1])
  for d in range(2, 2 * ry + 1):
    res.add_(out[:, :, d : ny + d])
  return res


def _box_sum(x: torch.Tensor, rx: int, ry: int) -> torch.Tensor:
  """Sum over a (2 rx + 1) x (2 ry + 1) box with zeros outside ``[B, H, W] -> [B, H, W]``."""
  padded = torch.nn.functional.pad(x, (ry, ry, rx, rx))
  return _valid_box_sum(padded, rx, ry)
