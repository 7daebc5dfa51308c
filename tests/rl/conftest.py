"""Fixtures of the rl tests: a PPO runner on a toy env, for the loop and the update."""

from types import SimpleNamespace

import pytest
import torch

from faststair.tasks.stages import PRETRAIN


class PointEnv:
  """A VecEnv stand-in for the loop tests: 2-D points pushed by the action, rewarded for
  staying near 0, episodes of 5 steps; its own seeded generator, so two copies replay the
  same rollout. ``unwrapped`` holds what `FastStairRunner.save` reads (no terrain)."""

  num_envs, num_actions, max_episode_length, device = 6, 2, 5, "cpu"

  def __init__(self, seed: int = 0):
    from tensordict import TensorDict

    self._td = TensorDict
    self.gen = torch.Generator().manual_seed(seed)
    self.x = torch.randn(self.num_envs, 2, generator=self.gen)
    self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long)
    self.cfg = {}
    self.unwrapped = SimpleNamespace(scene=SimpleNamespace(terrain=None), common_step_counter=0)

  def get_observations(self):
    return self._td({"actor": self.x.clone(), "critic": self.x.clone()}, batch_size=[6])

  def step(self, actions):
    self.x = self.x + 0.1 * actions.clamp(-1, 1)
    self.episode_length_buf += 1
    rewards = -self.x.square().sum(1)
    dones = (self.episode_length_buf >= self.max_episode_length).long()
    self.x[dones > 0] = torch.randn(int(dones.sum()), 2, generator=self.gen)
    self.episode_length_buf[dones > 0] = 0
    return self.get_observations(), rewards, dones, {"time_outs": dones.clone()}


@pytest.fixture
def point_runner():
  """``point_runner(log_dir=None, hooks=(), hidden=(8,), **algorithm)``: a `FastStairRunner`
  of the stage-1 PPO config on `PointEnv`, seeded, with small networks; `algorithm` overrides
  fields of the PPO settings."""
  from dataclasses import asdict, replace

  from faststair.rl.ppo_cfg import stairs_ppo_cfg
  from faststair.rl.runner import FastStairRunner

  def make(log_dir=None, hooks=(), hidden=(8,), **algorithm):
    cfg = stairs_ppo_cfg(PRETRAIN)
    cfg.actor.hidden_dims = cfg.critic.hidden_dims = hidden
    cfg.num_steps_per_env, cfg.save_interval, cfg.logger = 4, 2, "tensorboard"
    cfg.algorithm = replace(cfg.algorithm, **algorithm)
    torch.manual_seed(0)
    return FastStairRunner(PointEnv(), asdict(cfg), log_dir, "cpu", verbose=False, hooks=hooks)

  return make
