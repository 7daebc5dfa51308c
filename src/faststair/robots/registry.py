"""The robots FastStair knows, by name: ``robot_spec("g1")``, ``robot_spec("oli", path)``.

Another humanoid drops in as one more factory here, ``(description=None) -> RobotSpec``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import replace

from faststair.robots.feet import FootModel, foot_geom_names, with_feet
from faststair.robots.spec import RobotSpec
from faststair.utils.errors import FastStairInputError


def g1(description: str | os.PathLike | None = None, *, feet: FootModel = "capsules2") -> RobotSpec:
  """Unitree G1 (29 DoF) from mjlab's asset zoo, its soles collision model `feet`
  (`faststair.robots.feet`: mjlab's capsules, a box or four spheres per sole).

  Numbers read off the model in its knees-bent keyframe: CoM 0.672 m above the soles, sole
  sites 0.237 m apart, sole capsules spanning ~0.19 m x 0.07 m, pelvis 0.76 m over the soles.
  """
  if description is not None:
    raise FastStairInputError(
      f"--robot-description {description}: the G1 comes with mjlab and takes no description"
    )
  from mjlab.asset_zoo.robots import get_g1_robot_cfg
  from mjlab.asset_zoo.robots.unitree_g1.g1_constants import get_spec
  from mjlab.tasks.velocity.config.g1.env_cfgs import unitree_g1_rough_env_cfg

  from faststair.planner import PlannerCfg

  feet_geoms = foot_geom_names(feet)

  def entity_cfg():
    return replace(get_g1_robot_cfg(), spec_fn=with_feet(get_spec, feet))

  def velocity_env_cfg(play: bool = False):
    """mjlab's rough G1 task with this G1's soles (and its foot friction on them)."""
    cfg = unitree_g1_rough_env_cfg(play)
    cfg.scene.entities["robot"] = entity_cfg()
    cfg.events["foot_friction"].params["asset_cfg"].geom_names = feet_geoms
    return cfg

  return RobotSpec(
    name="g1",
    entity_cfg=entity_cfg,
    velocity_env_cfg=velocity_env_cfg,
    velocity_task_id="Mjlab-Velocity-Rough-Unitree-G1",
    base_body="pelvis",
    torso_body="torso_link",
    foot_sites=("left_foot", "right_foot"),
    foot_geoms=feet_geoms,
    planner=PlannerCfg(z0=0.67, step_width=0.24, pelvis_width=0.24, foot_size=(0.20, 0.07)),
    base_height=0.75,
    second_simulator=None if feet == "capsules" else (lambda: g1(feet="capsules")),
    randomized_bodies=(
      "pelvis",
      "torso_link",
      "waist_.*_link",
      ".*_hip_.*_link",
      ".*_knee_link",
      ".*_ankle_.*_link",
    ),
  )


def oli(description: str | os.PathLike | None = None) -> RobotSpec:
  """LimX Oli from its public description (see `faststair.robots.oli_mjlab.oli`)."""
  from faststair.robots.oli_mjlab import oli as make_oli

  return make_oli(description)


ROBOTS: dict[str, Callable[..., RobotSpec]] = {"g1": g1, "oli": oli}
"""Robot factories, ``(description=None) -> RobotSpec``."""


def robot_spec(name: str, description: str | os.PathLike | None = None) -> RobotSpec:
  """The spec of robot `name` (built from `description` for robots read from a path), or a
  `FastStairInputError` listing the known robots."""
  if name not in ROBOTS:
    raise FastStairInputError(f"unknown robot {name!r}; known robots: {sorted(ROBOTS)}")
  return ROBOTS[name](description)
