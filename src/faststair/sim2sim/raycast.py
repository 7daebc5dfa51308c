"""A scene in plain MuJoCo for the camera tools, and its true map: `faststair bench perception`
and `faststair plot perception` move a robot kinematically (no physics) in front of a scene
and compare its head camera's fused map with the ray-cast truth.

The scene is the one `faststair sim2sim` runs on (`faststair.terrain.scenes`, built by mjlab's
terrain generator around the robot's mjlab description), and the truth is the CPU engine's
vertical ray caster (`faststair.engines.mujoco_c.terrain_rays`) on the map scan's layout.
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch

from faststair.planner import PlannerCfg, cell_centers
from faststair.robots.spec import RobotSpec
from faststair.terrain.scenes import (
  SCENE_PATCH,
  SceneTerrainCfg,
  StairsLayout,
  TowerLayout,
  scene_layout,
)
from faststair.utils.frames import yaw_to_world_xy


def scene_model(robot: RobotSpec, scene: str) -> tuple[mujoco.MjModel, StairsLayout | TowerLayout]:
  """The robot (mjlab's entity description, compiled by plain MuJoCo) on the scene, with the
  robot's solver options (`RobotSpec.mujoco_options`), and the scene's layout."""
  from mjlab.scene import Scene, SceneCfg
  from mjlab.terrains import TerrainEntityCfg, TerrainGeneratorCfg

  layout = scene_layout(scene)  # an unknown scene is refused here
  terrain = TerrainEntityCfg(
    terrain_type="generator",
    terrain_generator=TerrainGeneratorCfg(
      size=SCENE_PATCH, sub_terrains={scene: SceneTerrainCfg(scene=scene)}
    ),
  )
  spec = Scene(SceneCfg(terrain=terrain, entities={"robot": robot.entity_cfg()}), device="cpu").spec
  model = spec.compile()
  robot.mujoco_options().apply(model)
  return model, layout


class MujocoMapScan:
  """The planner's map layout ray-cast straight down from a base pose onto a model's static
  terrain (geom group 0), as the training ``map_scan`` sensor sees it: rays start
  `origin_height` above the base, on a yaw-aligned grid centred under it."""

  def __init__(
    self,
    model: mujoco.MjModel,
    cfg: PlannerCfg,
    *,
    origin_height: float = 1.0,
    max_distance: float = 3.0,
    terrain_group: int = 0,
  ):
    from faststair.engines.mujoco_c.terrain_rays import StaticTerrainCaster

    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)  # the terrain's poses
    self.caster = StaticTerrainCaster(model, data, (terrain_group,))
    self.origin_height, self.max_distance = origin_height, max_distance
    x, y = (t.numpy().astype(np.float64) for t in cell_centers(cfg))
    self.grid = np.stack(np.meshgrid(x, y, indexing="ij"), -1)  # [H, W, 2], x-major

  def world_heights(self, base_pos: np.ndarray, yaw: float) -> np.ndarray:
    """Terrain heights ``[H, W]`` (world z; NaN where a ray misses within max_distance)."""
    ray_xy = base_pos[:2] + yaw_to_world_xy(self.grid, yaw)  # [H, W, 2] world
    z0 = base_pos[2] + self.origin_height
    pnt = torch.from_numpy(np.concatenate([ray_xy, np.full((*ray_xy.shape[:2], 1), z0)], -1))
    dist = self.caster.cast_down(pnt, self.max_distance)[0].numpy()
    return np.where(dist >= 0, z0 - dist, np.nan)
