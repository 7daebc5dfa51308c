"""The simulated head camera in the training simulator: its fused map agrees with the truth."""

import numpy as np
import torch

from faststair.robots import robot_spec
from faststair.tasks.stairs_env_cfg import stairs_env_cfg, use_camera_perception
from faststair.tasks.terrains import RandomTreadPyramidStairsCfg


def test_camera_map_matches_the_ray_cast_truth_on_stairs():
  from mjlab.envs import ManagerBasedRlEnv

  robot = robot_spec("g1")
  cfg = use_camera_perception(stairs_env_cfg(robot, "pretrain", play=True), robot)
  cfg.scene.num_envs = 2
  cfg.seed = 0
  gen = cfg.scene.terrain.terrain_generator
  gen.seed = 0
  gen.sub_terrains = {
    "stairs": RandomTreadPyramidStairsCfg(
      proportion=1.0, step_height_range=(0.15, 0.15), platform_width=0.6, border_width=1.0
    )
  }
  gen.num_rows = gen.num_cols = 1
  cfg.events.pop("randomize_terrain", None)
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
