"""`faststair bench planner`: the batched search against a serial QP solve of the same problem."""

from __future__ import annotations

import functools
import json
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from faststair.utils.errors import FastStairInputError

if TYPE_CHECKING:
  # numpy, torch, scipy, OSQP and the planner are imported where they run: `faststair bench
  # planner --help` must not wait for them.
  import numpy as np
  import torch

  from faststair.planner import PlannerCfg, PlannerInputs


@dataclass(kw_only=True)
class BenchPlannerArgs:
  """Time one full planner call (steepness + search) against a serial per-env QP solve."""

  device: str = "cpu"
  """Torch device for the batched planner: cpu or cuda."""
  batch_sizes: tuple[int, ...] = (1, 64, 512, 4096)
  """Numbers of environments (maps) per call."""
  repeats: int = 30
  """Timed calls per batch size (after warm-up)."""
  serial_envs: int = 4096
  """Environments the serial baseline solves one by one (its time is reported per call)."""
  compile: bool = True
  """Also time the torch.compile'd search (the path the training env uses)."""
  threads: int | None = None
  """torch CPU threads (default: torch's choice)."""
  out: Path | None = None
  """Write the results as JSON here."""
  seed: int = 0

  def run(self) -> dict:
    return bench_planner(self)


def make_batch(cfg: PlannerCfg, num_envs: int, seed: int) -> PlannerInputs:
  """Stair maps with random phase and gait states typical of running up stairs."""
  import torch

  from faststair.planner import PlannerInputs
  from faststair.terrain import stair_heights

  g = torch.Generator().manual_seed(seed)

  def u(lo, hi, *shape):
    return lo + (hi - lo) * torch.rand(*shape, generator=g)

  heights = stair_heights(cfg, num_envs, rise=0.17, tread=0.30, first_edge=u(-0.3, 0.0, num_envs))
  swing_left = torch.rand(num_envs, generator=g) < 0.5
  side = torch.where(swing_left, -1.0, 1.0)
  stance = torch.stack((u(-0.1, 0.1, num_envs), side * cfg.step_width / 2), -1)
  T = u(1 / 3, 0.5, num_envs)
  v_cmd = torch.stack((u(0.0, 1.6, num_envs), u(-0.3, 0.3, num_envs)), -1)
  xi = stance + torch.stack((u(0.0, 0.15, num_envs), -side * u(0.0, 0.06, num_envs)), -1)
  return PlannerInputs(
    heights, xi, stance, T * u(0, 1, num_envs), T, u(-0.6, 0.6, num_envs), v_cmd, swing_left
  )


class SerialQP:
  """The baseline the paper beats: one continuous QP per environment, solved in a loop.

  Variables z = [u_T, b] (stance-relative); objective a1||u - n||^2 + a2||b - b_nom||^2 plus
  the steepness linearised at the nominal target, a3 (S0 + grad S . (u - n)); constraints
  u + b = c (Eq. 3) and u inside the search window clipped to the map (a box, the convex
  relaxation of u in P). The steepness map is computed per environment with scipy.ndimage
  (Sobel, foot-box mean). OSQP is set up once and re-solved with `update` per environment,
  the fastest way to run a serial solver; P and A never change.
  """

  def __init__(self, cfg: PlannerCfg):
    import numpy as np
    import osqp
    import scipy.sparse as sp

    self.cfg = cfg
    a1, a2, _ = cfg.alpha
    P = sp.diags([2 * a1, 2 * a1, 2 * a2, 2 * a2]).tocsc()
    A = sp.csc_matrix(
      np.array([[1, 0, 1, 0], [0, 1, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0]], dtype=float)
    )
    self.solver = osqp.OSQP()
    self.solver.setup(
      P,
      np.zeros(4),
      A,
      -np.ones(4),
      np.ones(4),
      verbose=False,
      eps_abs=1e-6,
      eps_rel=1e-6,
      polishing=True,
    )

  def steepness(self, h: np.ndarray) -> np.ndarray:
    import numpy as np
    import scipy.ndimage as ndi

    gx = ndi.sobel(h, axis=0, mode="nearest")
    gy = ndi.sobel(h, axis=1, mode="nearest")
    slope = np.hypot(gx, gy) / (8 * self.cfg.resolution)
    return ndi.uniform_filter(slope, size=self.cfg.foot_kernel, mode="nearest")

  def solve(self, inputs: PlannerInputs, heights: np.ndarray) -> np.ndarray:
    """Map-frame footholds ``[B, 2]``, one solve per environment.

    `heights` is ``inputs.heights`` as float64 numpy ``[B, H, W]``, converted by the caller
    outside the timed solve."""
    import numpy as np
    import torch

    from faststair.planner import cell_index, sigma
    from faststair.planner.dcm import nominal_offset, nominal_step

    cfg = self.cfg
    a1, a2, a3 = cfg.alpha
    H, W = cfg.map_shape
    res = cfg.resolution
    xi, stance, t, T, k = inputs.xi, inputs.stance, inputs.t, inputs.T, inputs.k
    v_cmd, swing_left = inputs.v_cmd, inputs.swing_left
    sT = sigma(T, k, cfg.z0, cfg.gravity)
    c_all = ((xi - stance) * torch.exp(sT - sigma(t, k, cfg.z0, cfg.gravity))[:, None]).numpy()
    n_all = nominal_step(v_cmd, T, cfg.step_width, swing_left).numpy()
    b_all = nominal_offset(v_cmd, T, sT, cfg.pelvis_width, swing_left).numpy()
    stance = stance.numpy()
    # The cell nearest each nominal target, one interior cell in so that the central
    # differences of the steepness stay on the map.
    i_all, j_all = cell_index(cfg, torch.from_numpy(stance + n_all), clamp=False)
    i_all, j_all = i_all.clamp(1, H - 2).tolist(), j_all.clamp(1, W - 2).tolist()
    half = np.array(cfg.window) / 2
    lim = np.array(cfg.map_size) / 2
    out = np.empty((heights.shape[0], 2))
    for e in range(heights.shape[0]):
      steep = self.steepness(heights[e])
      n, c, b_nom = n_all[e], c_all[e], b_all[e]
      i, j = i_all[e], j_all[e]
      grad = np.array([steep[i + 1, j] - steep[i - 1, j], steep[i, j + 1] - steep[i, j - 1]]) / (
        2 * res
      )
      q = np.concatenate([-2 * a1 * n + a3 * grad, -2 * a2 * b_nom])
      lo = np.maximum(n - half, -lim - stance[e])
      hi = np.minimum(n + half, lim - stance[e])
      self.solver.update(q=q, l=np.concatenate([c, lo]), u=np.concatenate([c, hi]))
      result = self.solver.solve(raise_error=True)
      out[e] = result.x[:2] + stance[e]
    return out


def _time(fn, repeats: int, sync) -> list[float]:
  for _ in range(3):
    fn()
  sync()
  times = []
  for _ in range(repeats):
    t0 = time.perf_counter()
    fn()
    sync()
    times.append(time.perf_counter() - t0)
  return times


def _straddles(cfg: PlannerCfg, heights: torch.Tensor, xy: torch.Tensor) -> float:
  """Fraction of footholds whose foot box (cells under the sole) spans a height change."""
  from faststair.planner import cell_index

  fx, fy = (n // 2 for n in cfg.foot_kernel)
  i, j = cell_index(cfg, xy, clamp=False)
  bad = 0
  for e in range(xy.shape[0]):
    foot = heights[
      e, max(int(i[e]) - fx, 0) : int(i[e]) + fx + 1, max(int(j[e]) - fy, 0) : int(j[e]) + fy + 1
    ]
    bad += int(foot.numel() > 0 and float(foot.max() - foot.min()) > 1e-6)
  return bad / xy.shape[0]


def bench_planner(args: BenchPlannerArgs) -> dict:
  import numpy as np
  import osqp
  import torch

  from faststair.bench.memory import PeakTensorMemory
  from faststair.planner import PlannerCfg, plan_footholds

  if args.device.startswith("cuda") and not torch.cuda.is_available():
    raise FastStairInputError(f"--device {args.device}: no CUDA device is available here")
  if not args.batch_sizes or min(args.batch_sizes) < 1:
    raise FastStairInputError(f"--batch-sizes must be positive integers, got {args.batch_sizes}")
  if args.repeats < 1 or args.serial_envs < 1:
    raise FastStairInputError(
      f"--repeats and --serial-envs must be >= 1, got {args.repeats}, {args.serial_envs}"
    )
  if args.threads:
    torch.set_num_threads(args.threads)
  device = torch.device(args.device)
  sync = torch.cuda.synchronize if device.type == "cuda" else (lambda: None)
  variants = {"eager": PlannerCfg()}
  if args.compile:
    variants["compiled"] = PlannerCfg(compile=True)
  rows = []
  for num_envs in args.batch_sizes:
    batch = make_batch(variants["eager"], num_envs, args.seed).to(device)
    map_bytes = batch.heights.numel() * batch.heights.element_size()
    # Peak tensor memory of the eager path (a fused compiled graph can only keep less alive).
    with PeakTensorMemory().ignore(*batch.tensors()) as mem:
      plan_footholds(variants["eager"], batch)
    for name, cfg in variants.items():
      times = _time(functools.partial(plan_footholds, cfg, batch), args.repeats, sync)
      rows.append(
        dict(
          variant=name,
          num_envs=num_envs,
          median_ms=1e3 * statistics.median(times),
          p10_ms=1e3 * float(np.percentile(times, 10)),
          p90_ms=1e3 * float(np.percentile(times, 90)),
          peak_bytes=mem.peak_bytes,
          peak_over_map=mem.peak_bytes / map_bytes,
        )
      )
      r = rows[-1]
      print(
        f"  {name:>8} B={num_envs:>5}: median {r['median_ms']:8.3f} ms "
        f"[p10 {r['p10_ms']:.3f}, p90 {r['p90_ms']:.3f}]  peak {r['peak_bytes'] / 2**20:7.2f} MiB "
        f"({r['peak_over_map']:.2f}x the maps)",
        flush=True,
      )

  # The serial baseline, on the CPU, on the largest batch's first `serial_envs` maps.
  cfg = variants["eager"]
  num_serial = min(args.serial_envs, max(args.batch_sizes))
  batch = make_batch(cfg, num_serial, args.seed)
  qp = SerialQP(cfg)
  heights_np = batch.heights.double().numpy()
  t0 = time.perf_counter()
  serial_xy = qp.solve(batch, heights_np)
  serial_s = time.perf_counter() - t0
  ours = plan_footholds(cfg, batch)
  serial_per_env_ms = 1e3 * serial_s / num_serial
  largest = max(args.batch_sizes)
  best = min((r for r in rows if r["num_envs"] == largest), key=lambda r: r["median_ms"])
  serial_at_largest_ms = serial_per_env_ms * largest
  flat = make_batch(cfg, 256, args.seed + 1)
  flat.heights.zero_()
  agree = np.abs(
    qp.solve(flat, flat.heights.double().numpy()) - plan_footholds(cfg, flat).xy.numpy()
  )
  result = dict(
    device=str(device),
    torch_threads=torch.get_num_threads(),
    rows=rows,
    serial=dict(
      solver=f"OSQP {osqp.__version__}",
      num_envs=num_serial,
      total_s=serial_s,
      per_env_ms=serial_per_env_ms,
      at_largest_batch_ms=serial_at_largest_ms,
      stair_edge_straddle_fraction=_straddles(cfg, batch.heights, torch.from_numpy(serial_xy)),
    ),
    batched_stair_edge_straddle_fraction=_straddles(cfg, batch.heights, ours.xy),
    flat_ground_max_disagreement_m=float(agree.max()),
    largest_batch=largest,
    best_variant_at_largest=best["variant"],
    batched_ms_at_largest=best["median_ms"],
    speedup_serial_over_batched=serial_at_largest_ms / best["median_ms"],
  )
  print()
  print(
    f"serial OSQP: {serial_per_env_ms:.3f} ms per env over {num_serial} envs -> "
    f"{serial_at_largest_ms:.1f} ms for B={largest}"
  )
  print(
    f"footholds on a stair edge (17 cm rise, 30 cm tread): serial QP "
    f"{100 * result['serial']['stair_edge_straddle_fraction']:.1f}%, batched search "
    f"{100 * result['batched_stair_edge_straddle_fraction']:.1f}%; flat-ground max "
    f"disagreement {100 * result['flat_ground_max_disagreement_m']:.1f} cm"
  )
  print(
    f"batched ({best['variant']}) at B={largest}: {best['median_ms']:.2f} ms per call "
    "(target <= 10 ms)"
  )
  print(
    f"ratio serial/batched at B={largest}: {result['speedup_serial_over_batched']:.1f}x "
    "(target >= 25x)"
  )
  if args.out is not None:
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
  return result
