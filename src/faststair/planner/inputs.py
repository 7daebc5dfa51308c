"""One batch of planner inputs, as a value: what `plan_footholds` takes after its config."""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch


@dataclass
class PlannerInputs:
  """`plan_footholds` arguments for a batch of B environments (map frame)."""

  heights: torch.Tensor
  """``[B, H, W]`` elevation map."""
  xi: torch.Tensor
  """``[B, 2]`` DCM."""
  stance: torch.Tensor
  """``[B, 2]`` stance foot."""
  t: torch.Tensor
  """``[B]`` time since lift-off."""
  T: torch.Tensor
  """``[B]`` swing duration."""
  k: torch.Tensor
  """``[B]`` CoM height slope."""
  v_cmd: torch.Tensor
  """``[B, 2]`` commanded velocity."""
  swing_left: torch.Tensor
  """``[B]`` bool, the left foot swings."""

  def args(self) -> tuple[torch.Tensor, ...]:
    """Positional arguments of `plan_footholds` after the config."""
    return tuple(getattr(self, f.name) for f in fields(self))

  def to(self, device: torch.device | str) -> PlannerInputs:
    return PlannerInputs(*(x.to(device) for x in self.args()))
