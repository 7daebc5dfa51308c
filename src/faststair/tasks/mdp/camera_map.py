"""The actor's elevation map through the simulated head camera, in the training simulator.

A stateful observation term: each step it turns the head depth sensor's ray distances into a
z-depth image, applies the D435i's imperfections, back-projects and fuses it with
`faststair.perception.DepthMapFusion` (one memory per environment, reset with it), and
returns the map in the same layout and units as `elevation_map`.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import torch
from mjlab.managers.manager_base import ManagerTermBase
from mjlab.utils.lab_api.math import matrix_from_quat

from faststair.perception import DepthCameraCfg, DepthMapFusion, backproject, corrupt_depth
from faststair.perception.camera import pixel_rays
from faststair.perception.map_obs import relative_map
from faststair.tasks.names import FOOTHOLD_COMMAND, HEAD_DEPTH

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv


class fused_camera_map(ManagerTermBase):  # noqa: N801 - mjlab names terms as functions
  """Fused camera map, heights relative to the base ``[B, H * W]``; cells the camera has not
  seen read the stance sole's height (`faststair.perception.map_obs`), as in `elevation_map`.
  The memory is reset on both of mjlab's reset paths (the observation manager's `reset`)."""

  def __init__(self, cfg, env: ManagerBasedRlEnv):
    super().__init__(env)
    self.cmd = cmd = env.command_manager.get_term(cfg.params.get("command_name", FOOTHOLD_COMMAND))
    self.sensor = env.scene[cfg.params.get("sensor_name", HEAD_DEPTH)]
    self.cam = DepthCameraCfg()
    pattern = self.sensor.cfg.pattern
    self.mount_pos = torch.tensor(pattern.mount_pos, device=env.device)
    self.cam_to_body = pattern.camera_to_body().to(env.device)
    self.ray_norm = torch.linalg.vector_norm(pixel_rays(self.cam, env.device), dim=1)
    self.mapper = DepthMapFusion(cmd.cfg.planner, env.num_envs, device=env.device)
    self.robot = env.scene["robot"]
    self.gen = torch.Generator(device=env.device).manual_seed(0)
    self.last_map = torch.full(
      (env.num_envs, *cmd.cfg.planner.map_shape), torch.nan, device=env.device
    )
    self._reset_since_fused = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
    self._fused_at_step: int | None = None
    self.last_ms = float("nan")
    """Wall time of the last call: the depth image's corruption, back-projection and fusion
    [ms] (its rays are cast in ``sim.sense()``, with every ray sensor's)."""

  def reset(self, env_ids: torch.Tensor | slice | None) -> None:
    if env_ids is None or isinstance(env_ids, slice):
      env_ids = torch.arange(self._env.num_envs, device=self._env.device)
    self.mapper.reset(env_ids)
    self._reset_since_fused[env_ids] = True

  def __call__(self, env: ManagerBasedRlEnv, **_) -> torch.Tensor:
    start = time.perf_counter()
    out = self._fused(env)
    self.last_ms = 1e3 * (time.perf_counter() - start)
    return out

  def _fused(self, env: ManagerBasedRlEnv) -> torch.Tensor:
    data = self.sensor.data
    dist = data.distances  # [B, N]; rays are unit vectors, z-depth = dist / |pixel ray|
    depth = torch.where(dist >= 0, dist / self.ray_norm, torch.nan)
    depth = corrupt_depth(depth.view(-1, self.cam.height, self.cam.width), self.cam, self.gen)
    body_rot = matrix_from_quat(data.quat_w)  # the sensor frame is the mount body
    cam_pos = data.pos_w + torch.einsum("bij,j->bi", body_rot, self.mount_pos)
    cam_rot = body_rot @ self.cam_to_body
    points, valid = backproject(depth, self.cam, cam_pos, cam_rot)
    # mjlab computes every env's observations after a partial env.reset(env_ids); within the
    # same control step only the reset envs take a frame, so the others' memories are
    # untouched (no second, differently corrupted frame at the same time stamp).
    if self._fused_at_step == env.common_step_counter:
      valid = valid & self._reset_since_fused[:, None]
    self._fused_at_step = env.common_step_counter
    self._reset_since_fused[:] = False
    base = self.robot.data.root_link_pos_w
    t = float(env.common_step_counter) * env.step_dt
    self.last_map = self.mapper.update(points, valid, base, self.robot.data.heading_w, t)
    return relative_map(self.last_map, base[:, 2], self.cmd.stance_sole_z()).flatten(1)
