"""Observation terms: the elevation map in the planner's layout and the planner's target."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from mjlab.managers.scene_entity_config import SceneEntityCfg

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv

  from faststair.tasks.mdp.foothold_command import FootholdCommand

_ROBOT = SceneEntityCfg("robot")


def elevation_map(
  env: ManagerBasedRlEnv,
  command_name: str = "foothold",
  drop_prob: float = 0.0,
  asset_cfg: SceneEntityCfg = _ROBOT,
) -> torch.Tensor:
  """Terrain heights relative to the base, ``[B, H * W]`` flattened from ``[B, H, W]`` (x-major).

  Cell (i, j) is at x = (i - (H-1)/2) res, y = (j - (W-1)/2) res of the yaw-aligned base frame:
  the planner's layout. Cells without a hit, and a random `drop_prob` share of cells in
  training (dropped depth pixels), read 0 (the base height: a flat-ground prior).
  """
  cmd: FootholdCommand = env.command_manager.get_term(command_name)
  base_z = env.scene[asset_cfg.name].data.root_link_pos_w[:, 2]
  rel = cmd.heights_w - base_z[:, None, None]
  rel = torch.nan_to_num(rel, nan=0.0)
  if drop_prob > 0:
    rel = torch.where(torch.rand_like(rel) < drop_prob, torch.zeros_like(rel), rel)
  return rel.flatten(1)


def foothold_target_b(
  env: ManagerBasedRlEnv, command_name: str = "foothold", asset_cfg: SceneEntityCfg = _ROBOT
) -> torch.Tensor:
  """The planner's landing target and the swing reference in the yaw frame ``[B, 6]``."""
  cmd: FootholdCommand = env.command_manager.get_term(command_name)
  data = env.scene[asset_cfg.name].data
  yaw = data.heading_w
  cos, sin = torch.cos(yaw), torch.sin(yaw)

  def to_yaw(p_w: torch.Tensor) -> torch.Tensor:
    d = p_w - data.root_link_pos_w
    return torch.stack(
      (cos * d[:, 0] + sin * d[:, 1], -sin * d[:, 0] + cos * d[:, 1], d[:, 2]), dim=-1
    )

  return torch.cat((to_yaw(cmd.target_w), to_yaw(cmd.desired_w)), dim=-1)


def base_height(env: ManagerBasedRlEnv, command_name: str = "foothold") -> torch.Tensor:
  """Base height over the stance sole ``[B, 1]`` (privileged)."""
  cmd: FootholdCommand = env.command_manager.get_term(command_name)
  feet = cmd.feet_w()
  stance_z = torch.where(cmd.swing_left, feet[:, 1, 2], feet[:, 0, 2])
  return (cmd.robot.data.root_link_pos_w[:, 2] - stance_z)[:, None]


def joint_acc(env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
  """Joint accelerations ``[B, J]`` (privileged)."""
  return env.scene[asset_cfg.name].data.joint_acc


def joint_torques(env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
  """Actuator torques ``[B, J]`` (privileged)."""
  return env.scene[asset_cfg.name].data.actuator_force
