"""The simulated head camera in the training simulator: its fused map agrees with the truth."""

import numpy as np
import torch

from faststair.robots import robot_spec
from faststair.tasks.stairs_env_cfg import use_camera_perception


def test_camera_map_matches_the_ray_cast_truth_on_stairs(one_staircase_cfg):
  from mjlab.envs import ManagerBasedRlEnv

  robot = robot_spec("g1")
  cfg = use_camera_perception(one_staircase_cfg(0.15), robot)
  env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
  try:
    obs, _ = env.reset()
    for _ in range(5):
      obs, *_ = env.step(torch.zeros(2, env.action_manager.total_action_dim))
    term = env.observation_manager._group_obs_class_term_cfgs["actor"][0].func
    truth = env.command_manager.get_term("foothold").heights_w.numpy()
    fused = term.last_map.numpy()
    seen = np.isfinite(fused) & np.isfinite(truth)
    assert seen.mean() > 0.2  # the camera sees the map ahead of the robot
    assert (np.abs(fused - truth)[seen] < 0.02).mean() > 0.8
    assert torch.isfinite(obs["actor"]).all()
  finally:
    env.close()
