"""The offscreen camera of a task's clips (the env itself: `faststair.engines.make_env`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnvCfg


def offscreen_video_cfg(cfg: ManagerBasedRlEnvCfg, width: int, height: int) -> None:
  """mjlab's offscreen camera (``cfg.viewer``) for a clip (eval, play), in place: `width` x
  `height`, following robot 0 (its task's tracked body, else its root) from 4 m away and
  55 deg above the horizon (a lower camera stands inside the flights around an inverted
  pyramid's pit), robot 0 alone, without shadows, reflections or multisampling. On Mesa's software
  rasteriser (a machine without a GPU) mjlab's defaults take 3.6 s a frame at 640 x 480
  (shadows 4x, reflections 1.7x, 4x MSAA 2.3x, each neighbour robot's 390k mesh faces once
  more); these about 0.14 s."""
  from mjlab.viewer import ViewerConfig

  viewer = cfg.viewer
  viewer.width, viewer.height = width, height
  viewer.env_idx, viewer.max_extra_envs = 0, 0
  if viewer.origin_type in (ViewerConfig.OriginType.AUTO, ViewerConfig.OriginType.WORLD):
    viewer.origin_type = ViewerConfig.OriginType.ASSET_ROOT
  viewer.entity_name = "robot"
  viewer.distance, viewer.elevation = 4.0, -55.0
  viewer.enable_shadows = viewer.enable_reflections = False
  robot_spec_fn = cfg.scene.spec_fn

  def spec_fn(spec) -> None:
    if robot_spec_fn is not None:
      robot_spec_fn(spec)
    spec.visual.quality.offsamples = 0

  cfg.scene.spec_fn = spec_fn
