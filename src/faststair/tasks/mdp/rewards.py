"""FastStair's reward terms beyond mjlab's: the foothold reward and the Table I terms mjlab lacks.

Pure batched functions ``(env, **params) -> [num_envs]`` (or small classes where a term needs
the previous step), kernel in the name, sign in the weight (see `faststair.tasks.stages`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import torch
from mjlab.managers.manager_base import ManagerTermBase
from mjlab.managers.scene_entity_config import SceneEntityCfg
from mjlab.tasks.velocity import mdp as vel_mdp
from mjlab.utils.lab_api.math import quat_apply_inverse, yaw_quat

from faststair.tasks.names import FEET_CONTACT, FOOTHOLD_COMMAND, TWIST_COMMAND
from faststair.tasks.walk_levers import FEET_PHASE_APEX
from faststair.utils.frames import world_to_yaw_xy, yaw_of_quat

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv

  from faststair.tasks.mdp.foothold_command import FootholdCommand

_ROBOT = SceneEntityCfg("robot")


def foothold_tracking_exp(
  env: ManagerBasedRlEnv, command_name: str = FOOTHOLD_COMMAND, sharpness: float = 10.0
) -> torch.Tensor:
  """r_foot = exp(-10 ||p_f - p_f^d||) (paper Sec. III-B-2): swing sole vs its reference."""
  cmd: FootholdCommand = env.command_manager.get_term(command_name)
  error = torch.linalg.norm(cmd.swing_foot_w() - cmd.desired_w, dim=-1)
  return torch.exp(-sharpness * error)


def base_height_wrt_feet_exp(
  env: ManagerBasedRlEnv,
  target: float,
  std: float,
  command_name: str = FOOTHOLD_COMMAND,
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


def track_yaw_rate_exp(
  env: ManagerBasedRlEnv, std: float, command_name: str, asset_cfg: SceneEntityCfg = _ROBOT
) -> torch.Tensor:
  """exp(-(w_z,cmd - w_z)^2 / std^2) ``[num_envs]``, w_z the base's yaw rate (base frame).

  mjlab's `track_angular_velocity` puts the base's roll and pitch rates into the same error
  (its commanded w_x, w_y are zero), so a stepping gait that rocks the base earns little from
  it whatever its yaw, and its slope in w_z shrinks by the same factor: the walking
  protocol's stepping fork collected 2.5-5 % of the term's weight, with a mean yaw-rate error
  of 0.8-1.2 rad/s, and drifted 1-2.6 rad off its heading in 10 s. This is legged_gym's and
  holosoma's `tracking_ang_vel` kernel, the yaw rate alone; the roll and pitch rates stay
  charged by mjlab's `body_ang_vel` penalty.
  """
  data = env.scene[asset_cfg.name].data
  command = env.command_manager.get_command(command_name)[:, 2]
  return torch.exp(-torch.square(command - data.root_link_ang_vel_b[:, 2]) / std**2)


def gait_contact_phase_match(
  env: ManagerBasedRlEnv,
  command_name: str = FOOTHOLD_COMMAND,
  sensor_name: str = FEET_CONTACT,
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
  env: ManagerBasedRlEnv, sensor_name: str = FEET_CONTACT, ratio: float = 4.0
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


def feet_phase_target_height(
  progress: torch.Tensor, swing_left: torch.Tensor, apex: float
) -> torch.Tensor:
  """Clock target of each sole's height over the ground, (left, right) ``[B, 2]`` [m].

  The swing foot follows a bump h(s) = apex B(1 - |2s - 1|) of its swing progress s in [0, 1)
  ``[B]`` (`swing_left` ``[B]`` says which foot swings), i.e. apex B(2s) on the way up and
  apex B(2 - 2s) on the way down, with B(t) = t^3 + 3 t^2 (1 - t) = 3 t^2 - 2 t^3 the cubic
  Bezier of control points (0, 0, 1, 1) (UniLab's / holosoma's ``feet_phase`` bump):
  B(0) = 0, B(1) = 1 and B'(t) = 6 t (1 - t) vanishes at both, so h is 0 with zero vertical
  velocity at lift-off (s = 0) and touch-down (s = 1) and peaks at `apex` with zero velocity at
  s = 1/2 (h(1/4) = apex / 2). The stance foot's target is 0.
  """
  t = 1.0 - torch.abs(2.0 * progress - 1.0)  # 2s rising, 2 - 2s falling, in [0, 1]
  bump = apex * t * t * (3.0 - 2.0 * t)  # [B]
  zero = torch.zeros_like(bump)
  left = torch.where(swing_left, bump, zero)
  right = torch.where(swing_left, zero, bump)
  return torch.stack((left, right), dim=1)


def feet_phase_exp(height_b2: torch.Tensor, target_b2: torch.Tensor, sigma: float) -> torch.Tensor:
  """exp(-(e_L^2 + e_R^2) / sigma) ``[B]``, e = sole height - its target ``[B, 2]`` [m].

  `sigma` [m^2] divides the squared error as it is (UniLab's convention, not sigma^2): 0.008
  pays exp(-1) for a 9 cm miss of one foot. A NaN height (no ground seen under that sole)
  counts as no error, so the term neither pays nor charges for what the map did not observe.
  """
  error = torch.nan_to_num(height_b2 - target_b2, nan=0.0)
  return torch.exp(-torch.sum(torch.square(error), dim=1) / sigma)


def ground_under_soles_w(
  feet_w: torch.Tensor,
  feet_yaw: torch.Tensor,
  hits_w: torch.Tensor,
  hit: torch.Tensor,
  foot_size: tuple[float, float],
  reach: float = 0.02,
) -> torch.Tensor:
  """Highest terrain under each sole, world z ``[B, 2]`` (NaN where no point is under it).

  The ground points are ray hits, world ``[B, N, 3]`` with `hit` ``[B, N]`` marking the rays
  that hit, shared by both soles, or one set per sole, ``[B, 2, N, 3]`` and ``[B, 2, N]`` (the
  rays near each, `FootholdCommand.rays_near`); a sole is the `foot_size` (length, width)
  rectangle centred on its site
  `feet_w` ``[B, 2, 3]`` and turned by its heading `feet_yaw` ``[B, 2]``. A point p is under it
  when |R(yaw)^T (p - f)_xy| <= size / 2 componentwise. The maximum, not the nearest or the
  lowest point: a rigid sole rests on the highest terrain beneath it, so a foot standing on a
  tread with its heel over the edge is at height 0 there, not a riser above the step below, and
  a swing foot's clearance is over whatever is highest under it (what it would stub a toe on).
  A point more than `reach` [m] above the sole's site cannot be under it (the sole would be
  inside that step): a sole on a lower tread whose footprint, on the map's 5 cm grid, takes in
  a ray just past the riser ahead stands on its own tread, not 17 cm under the next one.
  """
  if hits_w.dim() == 3:  # one set for both soles
    hits_w, hit = hits_w[:, None], hit[:, None]  # [B, 1, N, 3], [B, 1, N]
  rel = hits_w[..., :2] - feet_w[:, :, None, :2]  # [B, 2, N, 2]
  rel = world_to_yaw_xy(rel, feet_yaw[..., None])  # in each sole's frame
  half_l, half_w = foot_size[0] / 2, foot_size[1] / 2
  inside = (rel[..., 0].abs() <= half_l) & (rel[..., 1].abs() <= half_w) & hit
  inside &= hits_w[..., 2] <= feet_w[:, :, None, 2] + reach
  z = torch.where(inside, hits_w[..., 2], -torch.inf)  # [B, 2, N]
  top = z.amax(dim=-1)
  return torch.where(torch.isfinite(top), top, torch.nan)


def feet_phase_height_exp(
  env: ManagerBasedRlEnv,
  command_name: str = FOOTHOLD_COMMAND,
  apex: float = FEET_PHASE_APEX,
  sigma: float = 0.008,
) -> torch.Tensor:
  """exp(-(e_L^2 + e_R^2) / sigma), e = sole height over the ground - its clock target, in (0, 1].

  A clock-driven swing-height term after UniLab's / holosoma's G1 ``feet_phase``, on
  FastStair's gait clock: the swing foot (the left for phi < 1/2, the right for phi >= 1/2)
  should follow the `feet_phase_target_height` bump of apex `apex` over its swing progress
  s = 2 (phi mod 1/2), the stance foot stay at 0. Theirs spreads one bump over each foot's
  whole cycle (feet pi apart, no foot held at 0); this one fits the bump in the clock's swing
  half, where Table I's swing reference also lifts the foot, so at the same gait frequency it
  rises twice as fast and their weights and sigma do not carry over one for one. The phase is
  the one at the end of this step, phi + f dt (rewards run after the physics, before the
  command manager advances the clock), so the target and the feet are of the same instant.

  Each sole's height is its site z minus the highest point of the noise-free map scan (the
  planner's `heights_w`, here as the sensor's hit points, which carry their world xy) under the
  sole's footprint (`ground_under_soles_w`, the planner's `foot_size`; only the rays of a
  window around each sole are tested, `FootholdCommand.rays_near`). Measured from the
  terrain under each foot rather than from the stance sole: at lift-off on a flight the swing
  foot is a step below (climbing down: above) the stance foot, and over the stance sole it would
  be charged a riser at the very moment its target is 0. The scan is the one of the pose the
  policy observed (rewards run after physics, before the next cast); it is world-fixed terrain,
  so only its xy coverage depends on that pose, and the feet stay well inside the 1.8 m x 1.2 m
  map. A standing sole site sits within ~1 cm of its ground (contact penetration, the sole
  collision model's offset), small against sqrt(sigma) = 9 cm.

  Paid under every command, as `gait_contact_phase_match`: the clock runs for every env and a
  zero command means stepping in place (Table I's foothold term asks for it). A robot standing
  still on flat ground scores exp(-h(s)^2 / sigma): 1 at lift-off and touch-down, exp(-1.01) at
  mid-swing with the default apex and sigma.
  """
  cmd: FootholdCommand = env.command_manager.get_term(command_name)
  feet_w = cmd.feet_w()  # [B, 2, 3] (left, right)
  feet_yaw = yaw_of_quat(cmd.robot.data.site_quat_w[:, cmd.site_ids])  # [B, 2]
  foot_size = cmd.planner_cfg.foot_size
  # Only the rays near a sole can be under it: each sole against its own window (25 of the
  # map's 925 rays for the G1's sole), the same maximum as over every ray.
  rays = cmd.rays_near(feet_w, radius=math.hypot(*foot_size) / 2)  # [B, 2, K]
  scan = cmd.sensor.data
  flat = rays.flatten(1)  # [B, 2K]
  hits_w = scan.hit_pos_w.gather(1, flat[..., None].expand(-1, -1, 3)).view(*rays.shape, 3)
  hit = (scan.distances.gather(1, flat) >= 0).view(rays.shape)  # [B, 2, K]
  ground = ground_under_soles_w(feet_w, feet_yaw, hits_w, hit, foot_size)
  phase = torch.remainder(cmd.phase + cmd.freq * env.step_dt, 1.0)  # at the feet's instant
  progress = 2.0 * torch.remainder(phase, 0.5)  # of the current swing, in [0, 1)
  target = feet_phase_target_height(progress, phase < 0.5, apex)
  return feet_phase_exp(feet_w[..., 2] - ground, target, sigma)


def feet_phase_travel_exp(
  env: ManagerBasedRlEnv,
  travel_std: float,
  command_name: str = FOOTHOLD_COMMAND,
  twist_name: str = TWIST_COMMAND,
  apex: float = FEET_PHASE_APEX,
) -> torch.Tensor:
  """`feet_phase_height_exp` x exp(-||v_cmd,xy - v_xy||^2 / travel_std^2), in (0, 1].

  The feet-phase term paid only as far as the robot travels as commanded: the product of the
  swing-height kernel and `track_planar_velocity_exp`'s kernel at `travel_std`. Stepping in
  place in time with the clock collects the plain term in full whatever the command (the
  walking protocol's third round: 53-58 % single support, no travel); gated, a robot stepping
  in place under a 0.6 m/s command earns exp(-0.36 / travel_std^2) of it (0.24 at std 0.5),
  so the clock's stepping pays once the steps carry the base, and the gate's slope pays the
  lean that starts them. Under a zero command the gate is 1 for a robot that stays put.
  """
  phase = feet_phase_height_exp(env, command_name, apex=apex)
  return phase * track_planar_velocity_exp(env, std=travel_std, command_name=twist_name)
