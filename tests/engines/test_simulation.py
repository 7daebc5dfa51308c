"""`MujocoCSimulation`'s stepping on mjbatch: the threads do not change the physics, a term's
write reaches C, and C keeps float64 wherever no term wrote."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from faststair.engines.mujoco_c import MujocoCRlEnv
from faststair.robots import robot_spec
from faststair.tasks.stages import PRETRAIN
from faststair.tasks.stairs_env_cfg import stairs_env_cfg

NUM_ENVS = 4


def _cfg():
  cfg = stairs_env_cfg(robot_spec("g1"), PRETRAIN)  # domain randomisation on
  cfg.scene.num_envs = NUM_ENVS
  cfg.seed = 5
  gen = cfg.scene.terrain.terrain_generator
  gen.seed = 5
  gen.num_rows, gen.num_cols = 2, 4
  return cfg


@pytest.fixture(scope="module")
def envs():
  pair = (MujocoCRlEnv(_cfg(), "cpu", threads=1), MujocoCRlEnv(_cfg(), "cpu", threads=2))
  yield pair
  for env in pair:
    env.close()


def _rollout(env, actions: list[torch.Tensor]) -> list[tuple[np.ndarray, dict]]:
  """Its C state and observations after each control step, from a seeded reset, with a push,
  an applied force, a model-row change and resets on the way (mjlab's random draws come from
  torch's global generator, so each env runs its rollout alone, from the same seed)."""
  env.reset(seed=3)
  out = []
  for step, a in enumerate(actions):
    obs = env.step(a)[0]
    out.append((env.sim.integration_states(), {k: v.clone() for k, v in obs.items()}))
    if step == 3:  # a velocity push on env 1, after the step's forward
      env.sim.data.qvel[1, 0] += 0.5
    if step == 4:  # a force on env 0's pelvis
      env.sim.data.xfrc_applied[0, 1, 0] += 40.0
    if step == 6:  # a model row of env 2 changed after the forward (friction)
      env.sim.model.geom_friction[2, :, 0] *= 0.5
    if step == 8:  # a reset of env 3 outside the step (mjlab's reset ends in a forward)
      env.reset(env_ids=torch.tensor([3]))
    if step == 9:  # the simulation's own reset of env 0, with no forward after it
      env.sim.reset(torch.tensor([0]))
  return out


def test_one_thread_and_two_step_bit_for_bit(envs):
  one, two = envs
  gen = torch.Generator().manual_seed(0)
  dim = one.action_manager.total_action_dim
  actions = [0.4 * torch.randn(NUM_ENVS, dim, generator=gen) for _ in range(12)]
  pairs = zip(_rollout(one, actions), _rollout(two, actions), strict=True)
  for step, ((state_a, obs_a), (state_b, obs_b)) in enumerate(pairs):
    assert np.array_equal(state_a, state_b), f"control step {step}"
    for group in obs_a:
      assert torch.equal(obs_a[group], obs_b[group]), f"{group} after control step {step}"


def test_a_term_write_reaches_c_and_the_rest_stays_float64(envs):
  env = envs[0]
  env.reset(seed=3)
  env.step(torch.zeros(NUM_ENVS, env.action_manager.total_action_dim))
  sim = env.sim
  m = sim.physics_model
  qvel_at = 1 + m.nq  # mjSTATE_INTEGRATION: time, qpos, qvel, ...
  sim.data.qvel[1, 0] += 0.5
  sim.forward()
  c = sim.integration_states()
  assert c[1, qvel_at] == float(sim.data.qvel[1, 0])  # the float32 value a term wrote
  # Elsewhere C's state is not rounded to float32: its float64 values are kept.
  qpos = c[:, 1 : 1 + m.nq]
  assert (qpos != qpos.astype(np.float32).astype(np.float64)).mean() > 0.5
  assert mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION) == c.shape[1]


def test_a_model_write_that_is_not_per_env_is_refused_at_build():
  """A term that writes a model field mjlab did not expand would change a model the batch's
  simulations never see: refused when the env is built, naming the field."""
  from mjlab.managers.event_manager import EventTermCfg

  from faststair.utils.errors import FastStairInputError

  def widen_margins(env, env_ids):
    del env_ids
    env.sim.model.geom_margin[0] = 0.01  # an unexpanded field: one row all envs share

  cfg = _cfg()
  cfg.events["widen_margins"] = EventTermCfg(mode="startup", func=widen_margins)
  with pytest.raises(FastStairInputError, match="model.geom_margin was changed by a task term"):
    MujocoCRlEnv(cfg, "cpu", threads=1)
