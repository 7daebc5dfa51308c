"""The elevation-map ray pattern: mjlab's grid, cast from above the base."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import torch
from mjlab.sensor import GridPatternCfg


@dataclass
class RaisedGridPatternCfg(GridPatternCfg):
  """A `GridPatternCfg` whose rays start `origin_height` above the sensor frame.

  Cast from the pelvis itself, rays would start inside the steps of an ascending flight:
  0.9 m ahead on 25 cm x 30 cm stairs the terrain is 0.75 m up, level with the G1's pelvis.
  """

  origin_height: float = 1.0
  """Height of the ray origins above the frame [m]."""

  def generate_rays(
    self, mj_model: mujoco.MjModel | None, device: str
  ) -> tuple[torch.Tensor, torch.Tensor]:
    offsets, directions = super().generate_rays(mj_model, device)
    offsets[:, 2] = self.origin_height
    return offsets, directions
