"""Observation terms: the gait clock, the elevation map in the planner's layout and the
planner's target."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from mjlab.managers.scene_entity_config import SceneEntityCfg

from faststair.perception.map_obs import relative_map
from faststair.tasks.names import FOOTHOLD_COMMAND
from faststair.utils.frames import world_to_yaw_xy

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv

  from faststair.tasks.mdp.foothold_command import FootholdCommand

_ROBOT = SceneEntityCfg("robot")


def elevation_map(
  env: ManagerBasedRlEnv,
  command_name: str = FOOTHOLD_COMMAND,
  drop_prob: float = 0.0,
  asset_cfg: SceneEntityCfg = _ROBOT,
) -> torch.Tensor:
  """Terrain heights relative to the base, ``[B, H * W]`` flattened from ``[B, H, W]`` (x-major).

  Cell (i, j) is at x = (i - (H-1)/2) res, y = (j - (W-1)/2) res of the yaw-aligned base frame:
  the planner's layout, ray-cast at the current pose (the command plans after this step's
  `sim.sense()`). Cells without a hit, and a random `drop_prob` share of cells in training
  (dropped depth pixels), read the stance sole's height (`faststair.perception.map_obs`).
  """
  cmd: FootholdCommand = env.command_manager.get_term(command_name)
  heights_w = cmd.heights_w
  drop = torch.rand_like(heights_w) < drop_prob if drop_prob > 0 else None
  base_z = env.scene[asset_cfg.name].data.root_link_pos_w[:, 2]
  return relative_map(heights_w, base_z, cmd.stance_sole_z(), drop).flatten(1)


def foothold_target_b(
  env: ManagerBasedRlEnv, command_name: str = FOOTHOLD_COMMAND, asset_cfg: SceneEntityCfg = _ROBOT
) -> torch.Tensor:
  """The planner's landing target and the swing reference in the yaw frame ``[B, 6]``."""
  cmd: FootholdCommand = env.command_manager.get_term(command_name)
  data = env.scene[asset_cfg.name].data
  yaw = data.heading_w

  def to_yaw(p_w: torch.Tensor) -> torch.Tensor:
    d = p_w - data.root_link_pos_w
    return torch.cat((world_to_yaw_xy(d[:, :2], yaw), d[:, 2:]), dim=-1)

  return torch.cat((to_yaw(cmd.target_w), to_yaw(cmd.desired_w)), dim=-1)


def base_height(env: ManagerBasedRlEnv, command_name: str = FOOTHOLD_COMMAND) -> torch.Tensor:
  """Base height over the stance sole ``[B, 1]`` (privileged)."""
  cmd: FootholdCommand = env.command_manager.get_term(command_name)
  return (cmd.robot.data.root_link_pos_w[:, 2] - cmd.stance_sole_z())[:, None]


def joint_acc(env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
  """Joint accelerations ``[B, J]`` (privileged)."""
  return env.scene[asset_cfg.name].data.joint_acc


def joint_torques(env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
  """Joint-space actuator torques ``[B, J]`` (privileged), in joint order like `joint_pos`
  and `joint_vel` (``actuator_force`` is in actuator order, which differs on the G1)."""
  return env.scene[asset_cfg.name].data.qfrc_actuator
