"""Foot collision models of the G1 on the stair task: contacts, `mj_step` cost, behaviour.

For each sole model (`faststair.robots.feet`: mjlab's 7 capsules, a box, 4 spheres) and each
ground (flat; a 15 cm staircase up), N robots of the task (CPU engine, disturbances off) run
a rollout under actions drawn as the recipe's initial policy draws them (Gaussian about the
default pose, std `--action-std`). Reported per model and ground:

- contacts per physics step (all, and those of the sole geoms), and `mj_step` microseconds on
  one thread, replayed in plain MuJoCo from the rollout's mid-episode states (the engine's own
  integration states, so every model is timed on the states it produced);
- the engine's env-steps/s over the rollout (2 threads, managers included);
- behaviour the terms see: the fraction of time each foot's contact sensor reports contact,
  the foothold reward and the planner's foot-to-reference distance, the episode terminations.

    python scripts/engines/foot_contacts.py --out docs/foot_contacts_g1.json
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import time

import mujoco
import numpy as np
import torch

from faststair.engines import make_env
from faststair.robots.feet import FOOT_MODELS
from faststair.robots.registry import g1
from faststair.tasks.stages import PRETRAIN
from faststair.tasks.stairs_env_cfg import (
  flat_ground,
  scale_disturbances,
  single_staircase,
  stairs_env_cfg,
)


def _cfg(feet: str, ground: str, n: int):
  robot = g1(feet=feet)
  cfg = stairs_env_cfg(robot, PRETRAIN)
  cfg.scene.num_envs = n
  cfg.seed = 1
  if ground == "flat":
    flat_ground(cfg, num_cols=4)
  else:
    single_staircase(cfg, rise=0.15, up=True, platform_width=1.0, tread=0.3, num_cols=4)
  scale_disturbances(cfg, 0.0)
  return robot, cfg


def _replay(model: mujoco.MjModel, states: np.ndarray, foot_geoms: set[int], reps: int):
  """(all contacts, sole contacts, mj_step us) per state, one thread, plain MuJoCo."""
  m = copy.copy(model)
  m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
  d = mujoco.MjData(m)
  spec = mujoco.mjtState.mjSTATE_INTEGRATION
  ncon, nfoot, us = [], [], []
  for s in states:
    mujoco.mj_setState(m, d, s, spec)
    mujoco.mj_forward(m, d)
    c = d.contact[: d.ncon]
    ncon.append(d.ncon)
    pairs = zip(c.geom1, c.geom2, strict=True)
    nfoot.append(sum(int(a in foot_geoms or b in foot_geoms) for a, b in pairs))
    times = []
    for _ in range(reps):
      mujoco.mj_setState(m, d, s, spec)
      t0 = time.perf_counter()
      mujoco.mj_step(m, d)
      times.append(time.perf_counter() - t0)
    us.append(1e6 * statistics.median(times))
  return ncon, nfoot, us


def measure(feet: str, ground: str, n: int, steps: int, action_std: float, reps: int) -> dict:
  robot, cfg = _cfg(feet, ground, n)
  env = make_env(cfg, "cpu", engine="mujoco")
  env.reset(seed=1)
  gen = torch.Generator().manual_seed(0)
  dim = env.action_manager.total_action_dim
  contact = env.scene["feet_ground_contact"]
  states, found, foothold, to_ref, terminated = [], [], [], [], 0
  names = env.reward_manager.active_terms
  fh = names.index("foothold") if "foothold" in names else None
  t0 = time.perf_counter()
  for k in range(steps):
    _, _, term, _, extras = env.step(action_std * torch.randn(n, dim, generator=gen))
    terminated += int(term.sum())
    found.append((contact.data.found > 0).float().mean(0))
    if fh is not None:
      foothold.append(float(env.reward_manager._step_reward[:, fh].mean()))
    metric = env.command_manager.get_term("foothold").metrics.get("foot_to_reference_m")
    if metric is not None:
      to_ref.append(float(metric.mean()))
    if k >= steps // 4 and k % max(1, steps // 16) == 0:
      states.append(env.sim.integration_states()[: max(1, 32 // 8)])
  wall = time.perf_counter() - t0
  model = env.sim.physics_model
  foot_ids = {
    mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"robot/{g}") for g in robot.foot_geoms
  }
  assert -1 not in foot_ids, robot.foot_geoms
  env.close()
  ncon, nfoot, us = _replay(model, np.concatenate(states), foot_ids, reps)
  return {
    "feet": feet,
    "ground": ground,
    "num_envs": n,
    "steps": steps,
    "contacts_per_step": statistics.mean(ncon),
    "sole_contacts_per_step": statistics.mean(nfoot),
    "mj_step_us_median": statistics.median(us),
    "replayed_states": len(us),
    "env_steps_per_s": n * steps / wall,
    "contact_fraction_left_right": torch.stack(found).mean(0).tolist(),
    "foothold_reward_mean": statistics.mean(foothold) if foothold else None,
    "foot_to_reference_m_mean": statistics.mean(to_ref) if to_ref else None,
    "terminations": terminated,
  }


def main() -> None:
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument("--num-envs", type=int, default=64)
  parser.add_argument("--steps", type=int, default=150)
  parser.add_argument("--action-std", type=float, default=0.3)
  parser.add_argument("--reps", type=int, default=20)
  parser.add_argument("--out", default=None)
  args = parser.parse_args()
  rows = []
  for ground in ("flat", "stairs15"):
    for feet in FOOT_MODELS:
      row = measure(feet, ground, args.num_envs, args.steps, args.action_std, args.reps)
      print(json.dumps(row), flush=True)
      rows.append(row)
  if args.out:
    with open(args.out, "w") as f:
      json.dump({"action_std": args.action_std, "rows": rows}, f, indent=1)


if __name__ == "__main__":
  main()
