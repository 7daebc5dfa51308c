"""The policy's elevation-map observation: one definition for training, the camera map and
sim2sim, so deployment sees the map the policy was trained on.

Heights are relative to the base, ``z_cell - z_base``. A cell without a height (a ray that
missed, a depth pixel that dropped out, a cell the camera has not seen yet) reads the height of
the **stance sole**, ``z_stance - z_base``: the ground the robot stands on, continued. That
invents no obstacle: reading 0 (the base's own height) would put a wall at pelvis height,
about 0.75 m above the G1's feet, wherever the map has a hole. The stance sole is the foot the
gait clock is not swinging (the right one while phi < 1/2: `faststair.planner.stance_foot`),
read from forward kinematics, so the robot knows it too. No observed/unobserved mask is
added: the filled value is a plausible surface, and the actor keeps its 925 map inputs.
"""

from __future__ import annotations

import torch


def relative_map(
  heights_w: torch.Tensor,
  base_z: torch.Tensor,
  stance_z: torch.Tensor,
  drop: torch.Tensor | None = None,
) -> torch.Tensor:
  """Map observation ``[B, H, W]``: heights relative to the base, unknown cells at the stance
  sole.

  Args:
    heights_w: world terrain heights ``[B, H, W]``, NaN where unknown.
    base_z: base height in the world ``[B]``.
    stance_z: stance-sole height in the world ``[B]``.
    drop: optional mask ``[B, H, W]`` of cells to treat as unknown (simulated dropout).
  """
  if heights_w.dim() != 3:
    raise ValueError(f"relative_map: heights_w must be [B, H, W], got {tuple(heights_w.shape)}")
  unknown = ~torch.isfinite(heights_w)
  if drop is not None:
    unknown = unknown | drop
  filled = torch.where(unknown, stance_z[:, None, None], heights_w)
  return filled - base_z[:, None, None]
