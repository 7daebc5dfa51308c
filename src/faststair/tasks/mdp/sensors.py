"""The map-scan sensor: mjlab's ray caster on a grid cast from above the base, counting its
casts so the planner knows when the map is of this step's pose."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import torch
from mjlab.sensor import GridPatternCfg, RayCastSensorCfg
from mjlab.sensor.raycast_sensor import RayCastSensor


@dataclass(kw_only=True)
class MapScanSensorCfg(RayCastSensorCfg):
  """mjlab's `RayCastSensorCfg`, building a `MapScanSensor`."""

  def build(self) -> MapScanSensor:
    return MapScanSensor(self)


class MapScanSensor(RayCastSensor):
  """A `RayCastSensor` with `sense_count`, the number of casts so far.

  mjlab casts the rays in `sim.sense()`, after `command_manager.compute` in its step; a
  command that read `data` there would get the previous step's hits (cast at the previous
  pose, and after a reset at the previous episode's location). The count lets the foothold
  command plan only once this step's cast exists.
  """

  def __init__(self, cfg: MapScanSensorCfg) -> None:
    super().__init__(cfg)
    self.sense_count = 0
    """Completed casts (`sim.sense()` calls) since the sensor was built."""
    self.current = True
    """True from a cast until the next physics substep or reset: the hits are of the state now.
    (True before the first cast too, so the managers' set-up may read the empty buffers.)"""

  def postprocess_rays(self) -> None:
    super().postprocess_rays()
    self.sense_count += 1
    self.current = True

  def update(self, dt: float) -> None:
    super().update(dt)
    self.current = False

  def reset(self, env_ids: torch.Tensor | slice | None = None) -> None:
    super().reset(env_ids)
    self.current = False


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


@dataclass
class HeadDepthPatternCfg(GridPatternCfg):
  """The simulated D435i as a ray pattern in the mount body's frame: one ray per depth pixel
  (`faststair.perception.DepthCameraCfg`), from `mount_pos`, tilted `pitch_deg` below the
  body's horizon. Use with ``ray_alignment="base"`` so the camera turns with the body."""

  mount_pos: tuple[float, float, float] = (0.08, 0.0, 0.43)
  pitch_deg: float = 50.0

  def camera_to_body(self) -> torch.Tensor:
    """Rotation of the camera's OpenCV axes (x right, y down, z forward) into the body frame."""
    import math

    p = math.radians(self.pitch_deg)
    forward = torch.tensor([math.cos(p), 0.0, -math.sin(p)])
    right = torch.tensor([0.0, -1.0, 0.0])
    down = torch.linalg.cross(forward, right)
    return torch.stack((right, down, forward), dim=1)

  def generate_rays(
    self, mj_model: mujoco.MjModel | None, device: str
  ) -> tuple[torch.Tensor, torch.Tensor]:
    from faststair.perception import DepthCameraCfg, pixel_rays

    rays = pixel_rays(DepthCameraCfg(), device)
    dirs = rays @ self.camera_to_body().to(device).T
    dirs = dirs / torch.linalg.vector_norm(dirs, dim=1, keepdim=True)
    offsets = torch.tensor(self.mount_pos, device=device).expand(len(dirs), 3).clone()
    return offsets, dirs
