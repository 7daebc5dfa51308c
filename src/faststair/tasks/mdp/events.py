"""Domain randomisation mjlab does not ship: contact restitution."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from mjlab.envs.mdp.dr._core import _randomize_model_field
from mjlab.managers.event_manager import requires_model_fields
from mjlab.managers.scene_entity_config import SceneEntityCfg

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv


@requires_model_fields("geom_solref")
def geom_restitution(
  env: ManagerBasedRlEnv,
  env_ids: torch.Tensor | None,
  damping_ratio_range: tuple[float, float],
  asset_cfg: SceneEntityCfg,
) -> None:
  """Randomise contact bounciness through the damping ratio solref[1] of the given geoms.

  MuJoCo's soft contacts have no restitution coefficient; a contact is a mass-spring-damper
  with time constant solref[0] and damping ratio solref[1]. Ratios below 1 are under-damped
  and rebound, ratios of 1 and above do not: randomising the ratio is MuJoCo's restitution.
  """
  _randomize_model_field(
    env,
    env_ids,
    "geom_solref",
    entity_type="geom",
    ranges=damping_ratio_range,
    operation="abs",
    asset_cfg=asset_cfg,
    axes=[1],
    default_axes=[1],
    valid_axes=[0, 1],
  )
