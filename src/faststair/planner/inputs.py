"""One batch of planner inputs, as a value: what `plan_footholds` takes after its config."""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch


@dataclass
class PlannerInputs:
  """`plan_footholds` inputs for a batch of B environments; planar quantities in the map frame
  (`_yaw`: origin under the base, x along its heading)."""

  heights: torch.Tensor
  """``[B, H, W]`` elevation map in the cfg's layout; NaN/inf cells are unobserved."""
  xi: torch.Tensor
  """``[B, 2]`` current DCM."""
  stance: torch.Tensor
  """``[B, 2]`` stance-foot position."""
  t: torch.Tensor
  """``[B]`` time since lift-off, 0 <= t <= T."""
  T: torch.Tensor
  """``[B]`` swing duration (> 0)."""
  k: torch.Tensor
  """``[B]`` CoM height slope over the swing, z(t) = k t + z0."""
  v_cmd: torch.Tensor
  """``[B, 2]`` commanded planar velocity."""
  swing_left: torch.Tensor
  """``[B]`` bool, True where the left foot swings."""

  def tensors(self) -> tuple[torch.Tensor, ...]:
    """The fields in declaration order."""
    return tuple(getattr(self, f.name) for f in fields(self))

  def to(self, device: torch.device | str) -> PlannerInputs:
    return PlannerInputs(*(x.to(device) for x in self.tensors()))
