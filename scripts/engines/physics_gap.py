"""Where the CPU engine's physics phase exceeds `bench env`'s bare mjbatch limit.

`bench env` times the task's physics model bare (one ``Batch.step(nstep=decimation)`` per
control step, the template model, nothing else) beside the engine's own physics phase (one
``Batch.step()`` per mjlab substep, mjlab's end-of-step ``forward()``, the per-env model rows).
This script steps the stair task (CPU engine, N envs, the recipe's N(0, 1) policy noise) to
mid-rollout, then times from the same states, on the same threads:

1. bare: ``Batch.step(nstep=decimation)`` on the template model (bench env's limit);
2. per substep: ``decimation`` calls of ``Batch.step()`` (mjlab's substep loop);
3. per substep + forward: 2 and one ``Batch.forward()`` (mjlab's step order);
4. the engine's own batch (per-env model rows), as 3;

and the map scan's rays from the same states: the engine's vertical-ray tables
(`StaticTerrainCaster`, torch) against mjbatch's ``Batch.rays`` (``mj_ray`` per ray on the
batch's threads, the sensor's geom groups), with their largest disagreement on hit distance.

    python scripts/engines/physics_gap.py --num-envs 256 --out docs/physics_gap_g1.json
"""

from __future__ import annotations

import argparse
import copy
import json
import time

import mujoco
import torch

from faststair.engines import make_env
from faststair.robots import robot_spec
from faststair.tasks.stages import PRETRAIN
from faststair.tasks.stairs_env_cfg import stairs_env_cfg


def _time(fn, reps: int) -> float:
  fn()  # warm-up: the workers' data
  t0 = time.perf_counter()
  for _ in range(reps):
    fn()
  return (time.perf_counter() - t0) / reps


def main() -> None:
  import mjbatch

  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--num-envs", type=int, default=256)
  ap.add_argument("--threads", type=int, default=2)
  ap.add_argument("--rollout", type=int, default=60, help="control steps before the timing")
  ap.add_argument("--reps", type=int, default=30)
  ap.add_argument("--out", default=None)
  a = ap.parse_args()
  cfg = stairs_env_cfg(robot_spec("g1"), PRETRAIN)
  cfg.scene.num_envs = a.num_envs
  env = make_env(cfg, "cpu", engine="mujoco", threads=a.threads)
  env.reset()
  gen = torch.Generator().manual_seed(0)
  shape = (env.num_envs, env.action_manager.total_action_dim)
  for _ in range(a.rollout):
    env.step(torch.randn(shape, generator=gen))
  sim, n, dec = env.sim, env.num_envs, env.cfg.decimation
  own = sim._batch  # the engine's batch, with its per-env model rows
  state = own.bind("state").copy()
  model = copy.copy(sim.physics_model)
  model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
  bare = mjbatch.Batch(model, n, num_threads=own.num_threads)

  def reset(batch):
    batch.bind("state")[:] = state

  def run(batch, calls):
    def go():
      reset(batch)
      calls(batch)

    return go

  arms = {
    "bare, nstep=decimation": run(bare, lambda b: b.step(nstep=dec)),
    "per substep": run(bare, lambda b: [b.step() for _ in range(dec)]),
    "per substep + forward": run(bare, lambda b: ([b.step() for _ in range(dec)], b.forward())),
    "engine's batch, per substep + forward": run(
      own, lambda b: ([b.step() for _ in range(dec)], b.forward())
    ),
  }
  reset_only = _time(lambda: reset(bare), a.reps)
  ms = {k: 1e3 * (_time(fn, a.reps) - reset_only) for k, fn in arms.items()}
  base = ms["bare, nstep=decimation"]
  for k, v in ms.items():
    print(f"{k:<40} {v:7.1f} ms per control step ({v / base:.2f}x bare)")
  own.bind("state")[:] = state  # the env's state as it was
  rays = _rays(sim, own, a.reps)
  for k, v in rays.items():
    print(f"rays: {k:<34} {v:9.3f}")
  env.close()
  if a.out:
    with open(a.out, "w") as f:
      out = {"num_envs": n, "threads": a.threads, "decimation": dec, "ms": ms, "rays": rays}
      json.dump(out, f, indent=1)


def _rays(sim, batch, reps: int) -> dict[str, float]:
  """The map scan's rays (its sensor's last world origins, straight down) by the engine's
  caster and by ``Batch.rays``: ms per cast of every env's rays, and the largest |difference|
  of the hit distance where both hit [m]."""
  import numpy as np

  # The sensor with the most rays: the elevation map's scan (37 x 25 per env).
  sensor, caster = max(sim._casters, key=lambda sc: sc[0]._cached_world_origins.shape[1])
  origins = sensor._cached_world_origins  # [n, rays, 3], this step's (mjlab's prepare)
  max_d = sensor.cfg.max_distance
  groups = sensor.cfg.include_geom_groups
  mask = np.zeros(6, np.uint8)
  mask[list(range(6) if groups is None else groups)] = 1
  pnt = np.ascontiguousarray(origins.numpy(), dtype=np.float64)
  vec = np.zeros_like(pnt)
  vec[..., 2] = -1.0
  dist = np.empty(pnt.shape[:2], np.float64)
  torch_ms = 1e3 * _time(lambda: caster.cast_down(origins, max_d), reps)
  mj_ms = 1e3 * _time(lambda: batch.rays(pnt, vec, dist, geomgroup=mask), max(1, reps // 10))
  ours = caster.cast_down(origins, max_d)[0].numpy()
  theirs = np.where((dist >= 0) & (dist <= max_d), dist, -1.0)
  both = (ours >= 0) & (theirs >= 0)
  gap = float(np.abs(ours[both] - theirs[both]).max()) if both.any() else float("nan")
  return {
    "rays per cast": float(dist.size),
    "sensors": float(len(sim._casters)),
    "caster ms": torch_ms,
    "Batch.rays ms": mj_ms,
    "Batch.rays / caster": mj_ms / torch_ms,
    "hit agreement": float(((ours >= 0) == (theirs >= 0)).mean()),
    "max |dist diff| m": gap,
  }


if __name__ == "__main__":
  main()
