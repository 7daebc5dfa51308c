"""The simulated head camera in the training simulator: its fused map agrees with the truth."""

import numpy as np
import pytest
import torch

from faststair.robots import robot_spec
from faststair.tasks.stairs_env_cfg import use_camera_perception


@pytest.fixture
def camera_env(one_staircase_cfg):
  """Two G1s on a 15 cm staircase, the actor's map through the simulated head camera."""
  from mjlab.envs import ManagerBasedRlEnv

  cfg = use_camera_perception(one_staircase_cfg(0.15), robot_spec("g1"))
  env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
  yield env
  env.close()


def _camera_term(env):
  """The actor's camera-map term (the one class term of the actor group)."""
  return env.observation_manager._group_obs_class_term_cfgs["actor"][0].func


def test_camera_map_matches_the_ray_cast_truth_on_stairs(camera_env):
  env = camera_env
  obs, _ = env.reset()
  for _ in range(5):
    obs, *_ = env.step(torch.zeros(2, env.action_manager.total_action_dim))
  term = _camera_term(env)
  truth = env.command_manager.get_term("foothold").heights_w.numpy()
  fused = term.last_map.numpy()
  seen = np.isfinite(fused) & np.isfinite(truth)
  assert seen.mean() > 0.2  # the camera sees the map ahead of the robot
  assert (np.abs(fused - truth)[seen] < 0.02).mean() > 0.8
  assert torch.isfinite(obs["actor"]).all()


def test_camera_memory_restarts_on_auto_reset_only_for_the_reset_env(camera_env):
  env = camera_env
  env.reset()
  zero = torch.zeros(2, env.action_manager.total_action_dim)
  for _ in range(4):
    env.step(zero)
  term = _camera_term(env)
  mapper = term.mapper
  before = env.common_step_counter * env.step_dt
  env.episode_length_buf[0] = env.max_episode_length  # env 0 times out in the next step
  env.step(zero)
  assert env.episode_length_buf[0] == 0 and env.episode_length_buf[1] > 0
  stamps = mapper.stamp
  # The reset env remembers only what its camera saw after the reset; the other env keeps
  # the cells it saw earlier.
  seen0 = torch.isfinite(stamps[0])
  assert seen0.any() and (stamps[0][seen0] > before).all()
  assert (stamps[1][torch.isfinite(stamps[1])] < before).any()


def test_partial_reset_leaves_the_other_envs_camera_memory_untouched(camera_env):
  env = camera_env
  env.reset()
  zero = torch.zeros(2, env.action_manager.total_action_dim)
  for _ in range(3):
    env.step(zero)
  mapper = _camera_term(env).mapper
  kept = mapper.heights[1].clone(), mapper.stamp[1].clone()
  env.reset(env_ids=torch.tensor([0]))
  torch.testing.assert_close(mapper.heights[1], kept[0], equal_nan=True)
  torch.testing.assert_close(mapper.stamp[1], kept[1])
  assert torch.isfinite(mapper.stamp[0]).any()  # the reset env took its first frame
