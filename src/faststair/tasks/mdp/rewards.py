"""FastStair's reward terms beyond mjlab's: the foothold reward and the Table I terms mjlab lacks.

Pure batched functions ``(env, **params) -> [num_envs]`` (or small classes where a term needs
the previous step), kernel in the name, sign in the weight (see `faststair.tasks.stages`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from mjlab.managers.manager_base import ManagerTermBase
from mjlab.managers.scene_entity_config import SceneEntityCfg

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv

  from faststair.tasks.mdp.foothold_command import FootholdCommand

_ROBOT = SceneEntityCfg("robot")


def foothold_tracking_exp(
  env: ManagerBasedRlEnv, command_name: str = "foothold", sharpness: float = 10.0
) -> torch.Tensor:
  """r_foot = exp(-10 ||p_f - p_f^d||) (paper Sec. III-B-2): swing sole vs its reference."""
  cmd: FootholdCommand = env.command_manager.get_term(command_name)
  error = torch.linalg.norm(cmd.swing_foot_w() - cmd.desired_w, dim=-1)
  return torch.exp(-sharpness * error)


def base_height_wrt_feet_exp(
  env: ManagerBasedRlEnv,
  target: float,
  std: float,
  command_name: str = "foothold",
  asset_cfg: SceneEntityCfg = _ROBOT,
) -> torch.Tensor:
  """exp(-((z_base - z_stance) - target)^2 / std^2): base height over the stance sole.

  Measured from the stance foot rather than the terrain under the base, so climbing a flight
  (terrain under the base is a step higher or lower than the feet) is not penalised.
  """
  cmd: FootholdCommand = env.command_manager.get_term(command_name)
  feet = cmd.feet_w()
  stance_z = torch.where(cmd.swing_left, feet[:, 1, 2], feet[:, 0, 2])
  height = env.scene[asset_cfg.name].data.root_link_pos_w[:, 2] - stance_z
  return torch.exp(-torch.square(height - target) / std**2)


def joint_power_l1(env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
  """Mechanical power sum_j |tau_j qdot_j| [W]."""
  data = env.scene[asset_cfg.name].data
  return torch.sum(torch.abs(data.actuator_force * data.joint_vel), dim=1)


def feet_stumble(
  env: ManagerBasedRlEnv, sensor_name: str = "feet_ground_contact", ratio: float = 4.0
) -> torch.Tensor:
  """Feet whose horizontal contact force exceeds `ratio` times the vertical: a toe on a riser."""
  force = env.scene[sensor_name].data.force  # [B, feet, 3]
  horizontal = torch.linalg.norm(force[..., :2], dim=-1)
  return torch.sum((horizontal > ratio * force[..., 2].abs()).float(), dim=1)


class torque_rate_l2(ManagerTermBase):  # noqa: N801 - mjlab names terms as functions
  """sum_j ((tau_j(t) - tau_j(t - dt)) / dt)^2 ... without the 1/dt^2: sum_j (delta tau_j)^2."""

  def __init__(self, cfg, env: ManagerBasedRlEnv):
    super().__init__(env)
    asset = env.scene[cfg.params.get("asset_cfg", _ROBOT).name]
    self._prev = torch.zeros_like(asset.data.actuator_force)

  def reset(self, env_ids: torch.Tensor | slice | None) -> None:
    self._prev[env_ids] = 0.0

  def __call__(self, env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    tau = env.scene[asset_cfg.name].data.actuator_force
    out = torch.sum(torch.square(tau - self._prev), dim=1)
    self._prev = tau.clone()
    return out


class base_lin_acc_l2(ManagerTermBase):  # noqa: N801
  """||a_base||^2 with a_base = (v(t) - v(t - dt)) / dt, world frame, gravity excluded."""

  def __init__(self, cfg, env: ManagerBasedRlEnv):
    super().__init__(env)
    asset = env.scene[cfg.params.get("asset_cfg", _ROBOT).name]
    self._prev = asset.data.root_link_lin_vel_w.clone()

  def reset(self, env_ids: torch.Tensor | slice | None) -> None:
    asset = self._env.scene["robot"]
    self._prev[env_ids] = asset.data.root_link_lin_vel_w[env_ids]

  def __call__(self, env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    v = env.scene[asset_cfg.name].data.root_link_lin_vel_w
    acc = (v - self._prev) / env.step_dt
    self._prev = v.clone()
    return torch.sum(torch.square(acc), dim=1)
