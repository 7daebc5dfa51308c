"""Sim-to-sim parity across the engines: the tower scene, built by `sim2sim_env_cfg` as
`faststair sim2sim` builds it, gives the same actor observation on the CPU engine (MuJoCo C,
its vertical ray caster on the tower's turned slabs) as on mjlab (MuJoCo Warp and its BVH
rays), for the G1 standing mid-climb with a turning command, after the reset and after one
control step; and one control step of physics agrees.

The robot is reset onto the tower's tenth step, facing along the climb, so the map holds
several steps of the spiral, whose slabs are boxes turned about z (the training terrain has
none: its boxes are axis-aligned)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from faststair.robots import robot_spec
from faststair.tasks.stages import PRETRAIN
from faststair.terrain.scenes import scene_layout

PROPRIO_ATOL = 1e-4
MAP_ATOL = 0.01
TWIST = (0.6, 0.0, 0.25)
"""The command: forward and turning (an order or sign slip shows)."""


def _env(engine: str):
  from faststair.engines import make_env
  from faststair.sim2sim.runner import sim2sim_env_cfg

  robot = robot_spec("g1")
  layout = scene_layout("tower")
  cfg = sim2sim_env_cfg(
    robot,
    PRETRAIN,
    "tower",
    profile=lambda env: torch.tensor([TWIST], device=env.device),
    gait_freq=1.25,
  )
  # Onto mid-tread of step 10 (the reset adds these offsets to the start pose), facing the
  # tangent.
  x0, y0, _ = layout.start_pose
  a = layout.riser_angle(10) + 0.5 * layout.step_angle
  R = layout.walk_radius
  cfg.events["reset_base"].params["pose_range"] = {
    "x": (R * math.cos(a) - x0,) * 2,
    "y": (R * math.sin(a) - y0,) * 2,
    "z": (11 * layout.rise + 0.01,) * 2,
    "yaw": (a + math.pi / 2,) * 2,
  }
  return make_env(cfg, "cpu", engine=engine, threads=1)


@pytest.fixture(scope="module")
def both():
  envs = {e: _env(e) for e in ("mujoco", "mjlab")}
  obs = {e: env.reset()[0] for e, env in envs.items()}
  yield envs, obs
  for env in envs.values():
    env.close()


def _terms(env, flat: torch.Tensor) -> dict[str, np.ndarray]:
  om = env.observation_manager
  out, i = {}, 0
  for name, (dim,) in zip(om.active_terms["actor"], om.group_obs_term_dim["actor"], strict=True):
    out[name] = flat[0, i : i + dim].numpy()
    i += dim
  return out


def _assert_same(envs, obs) -> None:
  ours, theirs = (_terms(envs[e], obs[e]["actor"]) for e in ("mujoco", "mjlab"))
  assert list(ours) == list(theirs)
  for name in ours:
    atol = MAP_ATOL if name == "elevation_map" else PROPRIO_ATOL
    np.testing.assert_allclose(ours[name], theirs[name], rtol=0, atol=atol, err_msg=name)
  heights = {e: env.command_manager.get_term("foothold").heights_w[0] for e, env in envs.items()}
  np.testing.assert_allclose(heights["mujoco"], heights["mjlab"], rtol=0, atol=MAP_ATOL)


def test_the_tower_observation_agrees_across_engines(both):
  envs, obs = both
  layout = scene_layout("tower")
  # The state is the intended one: up on the tower, the map spanning several of its steps
  # (turned boxes), the command the profile's.
  heights = envs["mujoco"].command_manager.get_term("foothold").heights_w[0]
  assert torch.isfinite(heights).all()
  assert len(torch.unique(torch.round(heights / layout.rise))) >= 5
  for env in envs.values():
    np.testing.assert_allclose(env.command_manager.get_command("twist")[0], TWIST, atol=1e-6)
  _assert_same(envs, obs)


def test_one_control_step_agrees_across_engines(both):
  envs, _ = both
  obs = {}
  for e, env in envs.items():
    obs[e] = env.step(torch.zeros(1, env.action_manager.total_action_dim))[0]
  q = {e: env.sim.data.qpos[0].numpy() for e, env in envs.items()}
  np.testing.assert_allclose(q["mujoco"][:3], q["mjlab"][:3], atol=1e-4)
  np.testing.assert_allclose(q["mujoco"][7:], q["mjlab"][7:], atol=1e-4)
  _assert_same(envs, obs)
