"""Terrain, in two modules:

- `faststair.terrain.heightmaps`: synthetic height maps ``[B, H, W]`` in the planner's map
  layout (stairs, rough ground), plain torch, for the planner's tests and benchmarks, and
  `staircase_height`, the one staircase profile (torch or numpy); re-exported here.
- `faststair.terrain.generators`: the training terrains, mjlab sub-terrain configs and the
  stair curriculum (`stairs_terrain_cfg`). Import it by its module path: it imports mjlab,
  which the planner-only users of this package must not pay for, so it is not imported here.
"""

from faststair.terrain.heightmaps import rough_heights, stair_heights, staircase_height

__all__ = ["rough_heights", "stair_heights", "staircase_height"]
