"""The AMP state s of the AMP baseline (Peng et al. 2021; Escontrela et al. 2022), one function
for the robot and for the reference clips, so the discriminator compares like with like.

s = [v_b (3), omega_b (3), g_b (3), q (J), qdot (J)] ``[..., 9 + 2 J]``:

- v_b, omega_b: the root's linear and angular velocity in its own frame, R^T v_w, R^T omega_w
  (R the root's orientation);
- g_b = R^T (0, 0, -1): the world's down in the root frame (its roll and pitch);
- q, qdot: the hinge joints in the robot's order [rad, rad/s].

Left out against Escontrela et al.'s state: the base height and the feet's positions. The clips'
ground is flat z = 0 while the task's is stairs, where "height over the ground" has no one value
and would score a climbing posture as a crouch; the feet relative to the base are a function of
q (forward kinematics) and add nothing the discriminator cannot read from q. The G1: J = 29,
D = 67.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from mjlab.managers.scene_entity_config import SceneEntityCfg
from mjlab.utils.lab_api.math import quat_apply_inverse

from faststair.utils.errors import FastStairInputError

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv

  from faststair.robots.motions import MotionClip

_ROBOT = SceneEntityCfg("robot")
BASE_DIM = 9
"""Entries of s before the joints: v_b, omega_b, g_b."""


def amp_state_kernel(
  root_quat_w: torch.Tensor,
  root_lin_vel_w: torch.Tensor,
  root_ang_vel_w: torch.Tensor,
  joint_pos: torch.Tensor,
  joint_vel: torch.Tensor,
) -> torch.Tensor:
  """s ``[N, 9 + 2 J]`` from the root's orientation ``[N, 4]`` (w, x, y, z), world-frame
  velocities ``[N, 3]`` and the joints ``[N, J]`` (module docstring)."""
  down_w = torch.zeros_like(root_lin_vel_w)
  down_w[:, 2] = -1.0
  return torch.cat(
    (
      quat_apply_inverse(root_quat_w, root_lin_vel_w),
      quat_apply_inverse(root_quat_w, root_ang_vel_w),
      quat_apply_inverse(root_quat_w, down_w),
      joint_pos,
      joint_vel,
    ),
    dim=-1,
  )


def amp_state_b(env: ManagerBasedRlEnv, asset_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
  """The robot's AMP state ``[num_envs, 9 + 2 J]`` (the ``amp`` observation group's term)."""
  data = env.scene[asset_cfg.name].data
  return amp_state_kernel(
    data.root_link_quat_w,
    data.root_link_lin_vel_w,
    data.root_link_ang_vel_w,
    data.joint_pos,
    data.joint_vel,
  )


def clip_amp_states(clip: MotionClip, device: str | torch.device = "cpu") -> torch.Tensor:
  """A clip's AMP states ``[T, 9 + 2 J]``, frame by frame, its joints in the robot's order."""

  def t(a) -> torch.Tensor:
    # A copy: the clip's arrays are read-only, which torch.as_tensor would warn about.
    return torch.tensor(a, dtype=torch.float32, device=device)

  return amp_state_kernel(
    t(clip.root_quat_w),
    t(clip.root_lin_vel_w),
    t(clip.root_ang_vel_w),
    t(clip.joint_pos),
    t(clip.joint_vel),
  )


def clip_amp_pairs(clips, device: str | torch.device = "cpu") -> torch.Tensor:
  """Every consecutive pair [s_t, s_{t+1}] of every clip ``[N, 2 D]`` (N = sum over clips of
  T - 1): the discriminator's expert data, one control step apart when the clips are at the
  policy's rate (`faststair.robots.motions.load_motions` checks it)."""
  pairs = []
  for clip in clips:
    s = clip_amp_states(clip, device)
    if s.shape[0] >= 2:
      pairs.append(torch.cat((s[:-1], s[1:]), dim=-1))
  if not pairs:
    raise FastStairInputError("no motion clip has two frames: the AMP baseline needs state pairs")
  return torch.cat(pairs, dim=0)
