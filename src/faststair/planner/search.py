"""The optimisation-to-search reformulation of paper Sec. III-A-4.

Problem (Eq. 2-4), in stance-relative coordinates:

  min_{u_T, b}  a1 ||u_T - [L_nom, W_nom]||^2 + a2 ||b - b_nom||^2 + a3 S(u_T)
  s.t.          u_T + b = xi_t e^(sigma(T) - sigma(t)),    u_T in P.

The equality constraint gives b for every candidate u_T, so the problem reduces to scoring
the map cells of a window around the nominal target and taking the argmin. Everything is
batched over environments and candidates. Steepness is evaluated only on the window
(plus the foot and Sobel margins), so no intermediate is larger than ``[B, H, W]``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields, replace

import torch

from faststair.planner.config import PlannerCfg, cell_coords, cell_index
from faststair.planner.dcm import nominal_offset, nominal_step, sigma
from faststair.planner.inputs import PlannerInputs
from faststair.planner.steepness import fill_unobserved, steepness_window


@dataclass(frozen=True)
class Footholds:
  """Planner output; planar quantities in the map frame."""

  xy: torch.Tensor
  """Target foothold u_T in the map frame ``[B, 2]``; the nominal target where not `valid`."""
  z: torch.Tensor
  """Terrain height at `xy` from the map ``[B]``; NaN where not `valid`."""
  cost: torch.Tensor
  """Cost of Eq. (2) at the chosen candidate ``[B]``; +inf where not `valid`."""
  offset: torch.Tensor
  """DCM offset b = xi_T - u_T at touch-down that `xy` implies ``[B, 2]``."""
  valid: torch.Tensor
  """False where no candidate in the window was on the map and observed ``[B]``."""


def plan_footholds(cfg: PlannerCfg, inputs: PlannerInputs) -> Footholds:
  """Pick each environment's swing-foot target by a discrete search over the map.

  Args:
    cfg: planner parameters.
    inputs: one batch of B environments (`PlannerInputs`: heights ``[B, H, W]`` in the cfg's
      layout, NaN/inf unobserved; DCM, stance foot and commanded velocity ``[B, 2]`` in the
      map frame; t, T, k ``[B]``; swing_left ``[B]`` bool).
  """
  if not isinstance(inputs, PlannerInputs):
    raise TypeError(
      f"plan_footholds(cfg, inputs): inputs must be a PlannerInputs, got {type(inputs).__name__}"
    )
  _check_shapes(cfg, inputs)
  heights = inputs.heights
  dtype = heights.dtype
  inputs = replace(inputs, **{name: getattr(inputs, name).to(dtype) for name in _FLOAT_INPUTS})
  # A sum is finite iff every term is: one cheap reduction decides whether any cell is
  # unobserved, so fully observed maps (training) skip the element-wise mask altogether. It
  # rides on the input check's one host sync.
  map_finite = _check_values(cfg, torch.isfinite(heights.sum()), inputs)
  if map_finite:
    observed = None
  else:
    observed = torch.isfinite(heights)
    inputs = replace(inputs, heights=fill_unobserved(heights, observed))
  search = _search_compiled() if cfg.compile else _search
  xy, z, cost, offset, valid = search(cfg, inputs, observed)
  return Footholds(xy=xy, z=z, cost=cost, offset=offset, valid=valid)


_FLOAT_INPUTS = ("xi", "stance", "t", "T", "k", "v_cmd")
"""The `PlannerInputs` fields taken in the map's dtype (checked for finite values in order)."""


def _search(
  cfg: PlannerCfg, inputs: PlannerInputs, observed: torch.Tensor | None
) -> tuple[torch.Tensor, ...]:
  """The search proper on validated inputs; `inputs.heights` finite, `observed` None if all are.

  Free of host syncs and data-dependent control flow, so `torch.compile` fuses it whole. The
  dataclass goes in as it is: dynamo reads its tensor fields as graph inputs (guarding on the
  object's type and the tensors' shapes, as for tensors passed one by one), so one graph covers
  the search and no unpacked signature is needed.
  """
  heights, xi, stance = inputs.heights, inputs.xi, inputs.stance
  t, T, k, v_cmd, swing_left = inputs.t, inputs.T, inputs.k, inputs.v_cmd, inputs.swing_left
  dtype, device = heights.dtype, heights.device
  num_envs, num_x, num_y = heights.shape
  a1, a2, a3 = cfg.alpha

  # Eq. (3): u_T + b = xi_t e^(sigma(T) - sigma(t)) =: c, all stance-relative.
  sigma_T = sigma(T, k, cfg.z0, cfg.gravity)
  growth = torch.exp(sigma_T - sigma(t, k, cfg.z0, cfg.gravity))
  c = (xi - stance) * growth[:, None]
  u_nom = nominal_step(v_cmd, T, cfg.step_width, swing_left)
  b_nom = nominal_offset(v_cmd, T, sigma_T, cfg.pelvis_width, swing_left)

  # Window of candidate cells centred on the cell nearest the nominal target; it may overhang
  # the map (unclamped centre), the cells off the map are masked below.
  target = stance + u_nom
  ci, cj = cell_index(cfg, target, clamp=False)
  hx, hy = cfg.window_half_cells
  ii = ci[:, None] + torch.arange(-hx, hx + 1, device=device)  # [B, Wx]
  jj = cj[:, None] + torch.arange(-hy, hy + 1, device=device)  # [B, Wy]
  in_x = (ii >= 0) & (ii < num_x)
  in_y = (jj >= 0) & (jj < num_y)
  ii_c, jj_c = ii.clamp(0, num_x - 1), jj.clamp(0, num_y - 1)

  # The quadratic terms separate into x and y parts: [B, Wx] + [B, Wy] -> [B, Wx, Wy].
  cell_x, cell_y = cell_coords(cfg, ii, jj, dtype)
  ux = cell_x - stance[:, :1]
  uy = cell_y - stance[:, 1:]
  qx = a1 * (ux - u_nom[:, :1]) ** 2 + a2 * (c[:, :1] - ux - b_nom[:, :1]) ** 2
  qy = a1 * (uy - u_nom[:, 1:]) ** 2 + a2 * (c[:, 1:] - uy - b_nom[:, 1:]) ** 2
  steep_win = steepness_window(cfg, heights, ci - hx, cj - hy, (2 * hx + 1, 2 * hy + 1))
  usable = (in_x[:, :, None] & in_y[:, None, :]).reshape(num_envs, -1)
  if observed is not None:
    flat = (ii_c[:, :, None] * num_y + jj_c[:, None, :]).reshape(num_envs, -1)
    usable = usable & observed.reshape(num_envs, -1).gather(1, flat)
  cost = (qx[:, :, None] + qy[:, None, :]).reshape(num_envs, -1) + a3 * steep_win.reshape(
    num_envs, -1
  )
  cost = torch.where(usable, cost, torch.full((), torch.inf, dtype=dtype, device=device))

  best_cost, best = cost.min(dim=1)
  valid = torch.isfinite(best_cost)
  wy = 2 * hy + 1
  bi = ii_c.gather(1, (best // wy)[:, None]).squeeze(1)
  bj = jj_c.gather(1, (best % wy)[:, None]).squeeze(1)
  cell_xy = torch.stack(cell_coords(cfg, bi, bj, dtype), -1)
  xy = torch.where(valid[:, None], cell_xy, target)
  z = heights.reshape(num_envs, -1).gather(1, (bi * num_y + bj)[:, None]).squeeze(1)
  z = torch.where(valid, z, torch.full((), torch.nan, dtype=dtype, device=device))
  return xy, z, best_cost, c - (xy - stance), valid


@functools.cache
def _search_compiled():
  # Built on first use: compiling costs ~20 s on a CPU (cached on disk afterwards).
  return torch.compile(_search, dynamic=False)


def _check_shapes(cfg: PlannerCfg, inputs: PlannerInputs) -> None:
  named = {f.name: getattr(inputs, f.name) for f in fields(inputs)}
  for name, x in named.items():
    if not isinstance(x, torch.Tensor):
      raise TypeError(f"plan_footholds: {name} must be a torch.Tensor, got {type(x).__name__}")
  heights, swing_left = inputs.heights, inputs.swing_left
  if heights.ndim != 3 or tuple(heights.shape[1:]) != cfg.map_shape:
    raise ValueError(
      f"plan_footholds: heights must be [B, H, W] = [B, {cfg.map_shape[0]}, {cfg.map_shape[1]}] "
      f"for map_size={cfg.map_size} at resolution={cfg.resolution}, got {tuple(heights.shape)}"
    )
  if not heights.is_floating_point():
    raise ValueError(f"plan_footholds: heights must be floating point, got {heights.dtype}")
  num_envs = heights.shape[0]
  expected = dict(
    xi=(num_envs, 2),
    stance=(num_envs, 2),
    v_cmd=(num_envs, 2),
    t=(num_envs,),
    T=(num_envs,),
    k=(num_envs,),
    swing_left=(num_envs,),
  )
  for name, shape in expected.items():
    x = named[name]
    if tuple(x.shape) != shape:
      raise ValueError(
        f"plan_footholds: {name} must have shape {list(shape)} to match heights "
        f"{list(heights.shape)}, got {list(x.shape)}"
      )
    if x.device != heights.device:
      raise ValueError(f"plan_footholds: {name} is on {x.device} but heights on {heights.device}")
  if swing_left.dtype != torch.bool:
    raise ValueError(f"plan_footholds: swing_left must be a bool tensor, got {swing_left.dtype}")


def _check_values(cfg: PlannerCfg, also: torch.Tensor, inputs: PlannerInputs) -> bool:
  """Raise on a bad input value; returns the boolean `also` fetched in the same host sync.

  One fused check, one sync per call; the slow diagnosis runs only on failure."""
  x = {name: getattr(inputs, name) for name in _FLOAT_INPUTS}
  t, T, k = x["t"], x["T"], x["k"]
  bad = {name: ~torch.isfinite(v) for name, v in x.items()}
  bad["T"] = bad["T"] | (T <= 0)
  bad["t"] = bad["t"] | (t < 0) | (t > T)
  bad["k"] = bad["k"] | (k * T + cfg.z0 <= 0)
  flags = torch.stack([b.reshape(b.shape[0], -1).any(dim=1) for b in bad.values()])
  any_bad, also_value = torch.stack((flags.any(), also.reshape(()))).tolist()
  if not any_bad:
    return bool(also_value)
  # Report T before t (a bad T also breaks t <= T), then in argument order.
  order = sorted(range(len(bad)), key=lambda n: list(bad)[n] != "T")
  names = list(bad)
  for n in order:
    name, value, row = names[n], x[names[n]], flags[n]
    if bool(row.any()):
      env = int(torch.nonzero(row)[0])
      rule = dict(
        T="finite and > 0",
        t="finite with 0 <= t <= T",
        k=f"finite with k T + z0 > 0 (z0={cfg.z0})",
      ).get(name, "finite")
      raise ValueError(
        f"plan_footholds: {name} must be {rule}; environment {env} has "
        f"{name}={value[env].tolist()} (T={T[env].item()})"
      )
