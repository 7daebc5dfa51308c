"""The MuJoCo C engine against mjlab (MuJoCo Warp, CPU) on the same task, seed and state.

Both envs are built from one config and seed, so mjlab's managers draw the same terrain, the same
randomised models and the same reset states on both; what differs is the physics and the rays
underneath. From that state: the observations (map within 1 cm), every reward term, the
terminations; then one control step of physics from the same actions.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from faststair.engines import make_env
from faststair.robots import robot_spec
from faststair.tasks.stages import PRETRAIN
from faststair.tasks.stairs_env_cfg import stairs_env_cfg

NUM_ENVS = 6


def _cfg(robot=None):
  cfg = stairs_env_cfg(robot or robot_spec("g1"), PRETRAIN)
  cfg.scene.num_envs = NUM_ENVS
  cfg.seed = 7
  gen = cfg.scene.terrain.terrain_generator
  gen.seed = 7
  gen.num_rows, gen.num_cols = 3, 4  # every terrain type, stairs up to 25 cm
  cfg.scene.terrain.max_init_terrain_level = 2
  cfg.observations["actor"].enable_corruption = False
  cfg.observations["actor"].terms["elevation_map"].params["drop_prob"] = 0.0
  return cfg


@pytest.fixture(scope="module")
def envs():
  pair = {engine: make_env(_cfg(), "cpu", engine=engine) for engine in ("mjlab", "mujoco")}
  yield pair
  for env in pair.values():
    env.close()


def _reset(pair) -> dict:
  return {name: env.reset(seed=11)[0] for name, env in pair.items()}


def _split(env, obs: dict, group: str) -> dict[str, torch.Tensor]:
  om = env.observation_manager
  names, dims = om.active_terms[group], [d[0] for d in om.group_obs_term_dim[group]]
  return dict(zip(names, torch.split(obs[group], dims, dim=1), strict=True))


def test_same_reset_state_on_both(envs):
  _reset(envs)
  a, b = (env.scene["robot"].data for env in envs.values())
  torch.testing.assert_close(a.joint_pos, b.joint_pos)
  torch.testing.assert_close(a.root_link_pose_w, b.root_link_pose_w, atol=1e-5, rtol=0)
  fa, fb = (env.sim.model.geom_friction[:] for env in envs.values())
  torch.testing.assert_close(fa, fb)  # the same randomised models
  assert not torch.equal(fa[0], fa[1])  # ... which are randomised per env


def test_observations_agree_from_the_same_state(envs):
  obs = _reset(envs)
  for group in ("actor", "critic"):
    a, b = (_split(env, obs[name], group) for name, env in envs.items())
    for term in a:
      tol = 0.01 if term == "elevation_map" else 1e-4
      diff = float((a[term] - b[term]).abs().max())
      assert diff <= tol, (group, term, diff)


def test_map_scan_agrees_with_mujoco_warp_rays_within_1cm(envs):
  _reset(envs)
  hits = {name: env.scene["map_scan"].data.hit_pos_w for name, env in envs.items()}
  dz = (hits["mjlab"][..., 2] - hits["mujoco"][..., 2]).abs()
  assert float(dz.max()) <= 0.01
  # The scan sees terrain features (not a flat floor everywhere), so the check has teeth.
  assert float(hits["mujoco"][..., 2].std()) > 0.01


def _step_both(pair) -> dict:
  g = torch.Generator().manual_seed(0)
  dim = pair["mjlab"].action_manager.total_action_dim
  actions = 0.3 * torch.randn(NUM_ENVS, dim, generator=g)
  return {name: env.step(actions) for name, env in pair.items()}


def test_one_control_step_of_physics_agrees(envs):
  _reset(envs)
  _step_both(envs)
  a, b = (env.scene["robot"].data for env in envs.values())
  assert float((a.joint_pos - b.joint_pos).abs().max()) < 1e-4
  assert float((a.root_link_pos_w - b.root_link_pos_w).abs().max()) < 1e-4
  assert float((a.joint_vel - b.joint_vel).abs().max()) < 1e-2
  assert float((a.root_link_lin_vel_w - b.root_link_lin_vel_w).abs().max()) < 1e-3


def test_rewards_terminations_and_observations_agree_after_a_step(envs):
  _reset(envs)
  out = _step_both(envs)
  ra, rb = (env.reward_manager._step_reward for env in envs.values())
  names = envs["mjlab"].reward_manager.active_terms
  # Relative to each term's size over the envs (terms that are 0 everywhere must stay 0).
  scale = ra.abs().amax(0).clamp(min=1e-6)
  rel = ((ra - rb).abs().amax(0) / scale).tolist()
  assert max(rel) <= 1e-3, dict(zip(names, rel, strict=True))
  assert (ra != 0).any(0).sum() >= 10  # most terms are live after a step: the check has teeth
  (_, _, term_a, out_a, _), (_, _, term_b, out_b, _) = out.values()
  assert torch.equal(term_a, term_b) and torch.equal(out_a, out_b)
  for group in ("actor", "critic"):
    a, b = (_split(env, out[name][0], group) for name, env in envs.items())
    for term in a:
      tol = 0.01 if term == "elevation_map" else 1e-3
      assert float((a[term] - b[term]).abs().max()) <= tol, (group, term)


def test_engine_choice_and_threads_are_checked_before_any_build():
  from faststair.engines import check_threads, default_threads, resolve_engine

  assert resolve_engine("auto", "cpu") == "mujoco"
  assert resolve_engine("auto", "cuda:0") == "mjlab"
  assert resolve_engine("mjlab", "cpu") == "mjlab"
  with pytest.raises(ValueError, match="--engine mujoco runs on the CPU; got --device cuda:0"):
    resolve_engine("mujoco", "cuda:0")
  with pytest.raises(ValueError, match="--engine must be one of auto, mjlab, mujoco; got 'warp'"):
    resolve_engine("warp", "cpu")
  assert check_threads(None) == default_threads()
  for bad in (0, -1, default_threads() + 1):
    with pytest.raises(
      ValueError, match=f"--threads must be in \\[1, {default_threads()}\\].*{bad}"
    ):
      check_threads(bad)


def test_each_env_steps_with_its_own_randomised_model_rows(envs):
  """One physics step of each env equals `mj_step` of MuJoCo C on that env's model rows (and
  differs from it on another env's rows, so the check has teeth)."""
  import copy

  import mujoco

  env = envs["mujoco"]
  _reset(envs)
  _step_both(envs)
  sim = env.sim
  assert not torch.allclose(sim.model.body_mass[0], sim.model.body_mass[1])  # randomised
  before = sim.integration_states()
  sim.step()
  after = sim.integration_states()
  spec = mujoco.mjtState.mjSTATE_INTEGRATION

  def stepped(i: int, rows_of: int) -> np.ndarray:
    m = copy.copy(sim.physics_model)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    for f in sim.expanded_fields:
      field = getattr(m, f)
      field[...] = getattr(sim.model, f)[rows_of].numpy().reshape(field.shape)
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, before[i], spec)
    mujoco.mj_step(m, d)
    out = np.empty_like(before[i])
    mujoco.mj_getState(m, d, out, spec)
    return out

  for i in range(NUM_ENVS):
    own = np.abs(stepped(i, i) - after[i]).max()
    other = np.abs(stepped(i, (i + 1) % NUM_ENVS) - after[i]).max()
    assert own < 1e-6, (i, own)  # the rows in C keep float64 where no event wrote them
    assert other > 100 * max(own, 1e-9), (i, own, other)


def test_a_diverging_env_is_not_put_back_at_its_start(envs):
  """MuJoCo C's auto-reset is off: the NaN reaches mjlab, as on MuJoCo Warp."""
  env = envs["mujoco"]
  _reset(envs)
  env.sim.data.qvel[0, 0] = float("nan")
  env.sim.step()
  qpos = env.sim.data.qpos[:]
  assert torch.isnan(qpos[0]).any()
  assert torch.isfinite(qpos[1:]).all()
  _reset(envs)  # the module's envs, usable again


def test_fields_the_engine_does_not_compute_are_refused():
  from faststair.engines.mujoco_c.simulation import MirrorUnavailable

  env = make_env(_cfg(), "cpu", engine="mujoco", threads=1)
  try:
    assert env.sim.data.nworld == NUM_ENVS
    for name in ("contact", "efc", "nacon"):
      with pytest.raises(MirrorUnavailable, match=f"sim.data.{name} is not computed"):
        getattr(env.sim.data, name)
  finally:
    env.close()


def test_oli_one_control_step_agrees_within_its_contact_difference(oli_description):
  """Oli's collision capsules and cylinders against the terrain's boxes are multi-contact
  pairs that MuJoCo Warp caps at one contact each (its MULTICCD warning): on a 4-env reset
  state MuJoCo C finds 10 contacts where MuJoCo Warp finds 5 (docs/engines.md). One control
  step still agrees within 5e-4 rad in the joints and 1e-4 m in the base (measured on 4 envs:
  1.0e-4 and 1.0e-5; the G1: 6e-8 and 1e-6); velocities, which the contact forces drive,
  within 5e-2 and 1e-2 (measured 8e-3 and 1.3e-3)."""
  pair = {
    engine: make_env(_cfg(robot_spec("oli", oli_description)), "cpu", engine=engine)
    for engine in ("mjlab", "mujoco")
  }
  try:
    _reset(pair)
    a, b = (env.scene["robot"].data for env in pair.values())
    torch.testing.assert_close(a.joint_pos, b.joint_pos)
    _step_both(pair)
    assert float((a.joint_pos - b.joint_pos).abs().max()) < 5e-4
    assert float((a.root_link_pos_w - b.root_link_pos_w).abs().max()) < 1e-4
    assert float((a.joint_vel - b.joint_vel).abs().max()) < 5e-2
    assert float((a.root_link_lin_vel_w - b.root_link_lin_vel_w).abs().max()) < 1e-2
    # The step moved the robots (the comparison is not of two resting states).
    assert float(a.joint_vel.abs().max()) > 0.1
  finally:
    for env in pair.values():
      env.close()
