"""The gait clock's feet: which of a (left, right) pair swings and which stands.

The clock swings the left foot while `swing_left` (phase in [0, 1/2)) and the right one
otherwise; the other foot is the stance foot. Per-foot values come as pairs ``[B, 2, ...]``
(index 0 left, 1 right: site positions ``[B, 2, 3]``, sole heights ``[B, 2]``).
"""

from __future__ import annotations

import torch


def _per_env(swing_left: torch.Tensor, feet: torch.Tensor) -> torch.Tensor:
  """`swing_left` ``[B]`` shaped to broadcast against one foot's values ``[B, ...]``."""
  return swing_left.reshape(-1, *([1] * (feet.dim() - 2)))


def swing_foot(feet: torch.Tensor, swing_left: torch.Tensor) -> torch.Tensor:
  """The swing foot's values ``[B, ...]`` of (left, right) pairs ``[B, 2, ...]``."""
  return torch.where(_per_env(swing_left, feet), feet[:, 0], feet[:, 1])


def stance_foot(feet: torch.Tensor, swing_left: torch.Tensor) -> torch.Tensor:
  """The stance foot's values ``[B, ...]`` of (left, right) pairs ``[B, 2, ...]``: the right
  one while the left swings."""
  return torch.where(_per_env(swing_left, feet), feet[:, 1], feet[:, 0])
