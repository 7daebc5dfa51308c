"""FastStair's reward terms beyond mjlab's: the foothold reward and the Table I terms mjlab lacks.

Pure batched functions ``(env, **params) -> [num_envs]`` (or small classes where a term needs
the previous step), kernel in the name, sign in the weight (see `faststair.tasks.stages`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from mjlab.managers.manager_base import ManagerTermBase
from mjlab.managers.scene_entity_config import SceneEntityCfg
from mjlab.tasks.velocity import mdp as vel_mdp
from mjlab.utils.lab_api.math import quat_apply_inverse, yaw_quat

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
  height = env.scene[asset_cfg.name].data.root_link_pos_w[:, 2] - cmd.stance_sole_z()
  return torch.exp(-torch.square(height - target) / std**2)


def joint_power_l1(env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
  """Mechanical power sum_j |tau_j qdot_j| [W], tau the joint-space actuator torque.

  Joint space on both sides: ``actuator_force`` is in actuator order, ``joint_vel`` in joint
  order, and on the G1 those differ (actuator 0 is a shoulder, joint 0 a hip).
  """
  data = env.scene[asset_cfg.name].data
  return torch.sum(torch.abs(data.qfrc_actuator * data.joint_vel), dim=1)


def track_planar_velocity_exp(
  env: ManagerBasedRlEnv, std: float, command_name: str, asset_cfg: SceneEntityCfg = _ROBOT
) -> torch.Tensor:
  """exp(-||v_cmd,xy - v_xy||^2 / std^2), v_xy the base velocity in the yaw frame.

  The paper tracks the commanded planar velocity. mjlab's `track_linear_velocity` also adds
  v_z^2 to the error, but climbing at speed v needs v_z = v rise / tread: at 1.6 m/s on
  17 x 30 cm stairs that term alone leaves 4 % of the reward. Vertical bobbing stays charged
  by Table I's base acceleration term, which does not penalise a steady climb.
  """
  data = env.scene[asset_cfg.name].data
  command = env.command_manager.get_command(command_name)[:, :2]
  v_yaw = quat_apply_inverse(yaw_quat(data.root_link_quat_w), data.root_link_lin_vel_w)
  error = torch.sum(torch.square(command - v_yaw[:, :2]), dim=1)
  return torch.exp(-error / std**2)


def gait_contact_phase_match(
  env: ManagerBasedRlEnv,
  command_name: str = "foothold",
  sensor_name: str = "feet_ground_contact",
  double_support: float = 0.15,
) -> torch.Tensor:
  """Fraction of the two feet whose ground contact agrees with the gait clock, in [0, 1].

  The clock's stance foot should touch the ground and its swing foot should not (left swing for
  phi in [0, 1/2), right for [1/2, 1)). Within `double_support` of the swing's duration after
  lift-off and before touch-down, the swing foot agrees either way: a real gait has double
  support there, the clock none; the stance foot must always be down.

  Scored against the clock whatever the twist command: the clock runs for every env, and
  Table I's foothold term pays the swing foot for following its reference (a step in place
  under a zero command), so a standing exception here would pay the opposite. A robot standing
  on both feet scores (1 + 2 x 0.15) / 2 = 0.65 over a cycle, one stepping with the clock 1: the
  dense signal of unitree_rl_gym's ``contact`` and unitree_rl_lab's ``feet_gait``
  (docs/learning.md). It reads the phase the policy observed with the contact after the step's
  physics, as mjlab's feet terms read this sensor. The sensor's feet are (left, right), the
  order of the robot's `foot_sites`.
  """
  cmd: FootholdCommand = env.command_manager.get_term(command_name)
  contact = env.scene[sensor_name].data.found > 0  # [B, 2] (left, right)
  swing = torch.stack((cmd.swing_left, ~cmd.swing_left), dim=1)  # [B, 2]
  progress = 2.0 * torch.remainder(cmd.phase, 0.5)  # of the current swing, in [0, 1)
  either = (progress < double_support) | (progress > 1.0 - double_support)  # [B]
  agree = (contact != swing) | (swing & either[:, None])
  return agree.float().mean(dim=1)


def feet_stumble(
  env: ManagerBasedRlEnv, sensor_name: str = "feet_ground_contact", ratio: float = 4.0
) -> torch.Tensor:
  """Feet whose horizontal contact force exceeds `ratio` times the vertical: a toe on a riser."""
  force = env.scene[sensor_name].data.force  # [B, feet, 3]
  horizontal = torch.linalg.norm(force[..., :2], dim=-1)
  return torch.sum((horizontal > ratio * force[..., 2].abs()).float(), dim=1)


class torque_rate_l2(ManagerTermBase):  # noqa: N801 - mjlab names terms as functions
  """sum_j ((tau_j(t) - tau_j(t - dt)) / dt)^2 [N^2 m^2 / s^2], tau the joint-space actuator
  torque, dt the control period.

  A rate, so one weight means the same at 50 and 100 Hz; Table I's -1.5e-7 sits beside the
  joint-acceleration L2's -5e-7, the scale of a squared rate (without 1/dt^2 the term would be
  ~2500 times weaker at 50 Hz and do nothing). An episode's first step has no previous torque
  of that episode: it pays 0, rather than the jump from zero (or from the previous episode's
  last torque) to the reset pose's torque.
  """

  def __init__(self, cfg, env: ManagerBasedRlEnv):
    super().__init__(env)
    asset = env.scene[cfg.params.get("asset_cfg", _ROBOT).name]
    self._prev = torch.zeros_like(asset.data.qfrc_actuator)
    self._fresh = torch.ones(env.num_envs, dtype=torch.bool, device=env.device)

  def reset(self, env_ids: torch.Tensor | slice | None) -> None:
    self._fresh[slice(None) if env_ids is None else env_ids] = True

  def __call__(self, env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    tau = env.scene[asset_cfg.name].data.qfrc_actuator
    out = torch.sum(torch.square((tau - self._prev) / env.step_dt), dim=1)
    out = torch.where(self._fresh, torch.zeros_like(out), out)
    self._prev = tau.clone()
    self._fresh[:] = False
    return out


class base_lin_acc_l2(ManagerTermBase):  # noqa: N801
  """||a_base||^2 with a_base = (v(t) - v(t - dt)) / dt, world frame, gravity excluded.

  On reset, v(t - dt) is the velocity the reset wrote. mjlab resets reward terms before its
  `forward()`, so the cvel-derived ``root_link_lin_vel_w`` still holds the previous episode's
  last velocity then; the free joint's ``qvel[0:3]`` (the world-frame velocity of the root
  body's origin, the same point) is already the reset's.
  """

  def __init__(self, cfg, env: ManagerBasedRlEnv):
    super().__init__(env)
    self._asset = env.scene[cfg.params.get("asset_cfg", _ROBOT).name]
    self._prev = self._reset_velocity().clone()

  def _reset_velocity(self) -> torch.Tensor:
    data = self._asset.data
    return data.data.qvel[:, data.indexing.free_joint_v_adr[:3]]

  def reset(self, env_ids: torch.Tensor | slice | None) -> None:
    ids = slice(None) if env_ids is None else env_ids
    self._prev[ids] = self._reset_velocity()[ids]

  def __call__(self, env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    v = env.scene[asset_cfg.name].data.root_link_lin_vel_w
    acc = (v - self._prev) / env.step_dt
    self._prev = v.clone()
    return torch.sum(torch.square(acc), dim=1)


class feet_swing_height(vel_mdp.feet_swing_height):  # noqa: N801
  """mjlab's swing-height penalty (each foot's peak clearance over the terrain in its swing,
  scored at landing against the target), with the peaks cleared on both reset paths: mjlab's
  term keeps them across episodes, so a reset robot's first landing would be scored against
  the highest point of its previous episode's last swing (wherever that episode ended)."""

  def reset(self, env_ids: torch.Tensor | slice | None = None) -> None:
    self.peak_heights[slice(None) if env_ids is None else env_ids] = 0.0
