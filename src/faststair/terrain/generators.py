"""Training terrains (mjlab sub-terrains) of the stair task (paper Sec. IV-B).

Flat ground, rough ground, pyramid stairs up and inverted pyramid stairs down. Each stair patch
draws its tread depth from 0.25-0.35 m, so one column per direction covers the range (as many
box geoms as mjlab's rough set, which keeps collision detection as cheap). In curriculum mode
each type gets one column and the rows raise the difficulty: the stair rise goes from 3 cm to
25 cm (the paper's evaluation height).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np
from mjlab.terrains import (
  BoxInvertedPyramidStairsTerrainCfg,
  BoxPyramidStairsTerrainCfg,
  TerrainGeneratorCfg,
)
from mjlab.terrains.config import flat, random_rough

STEP_HEIGHT_RANGE = (0.03, 0.25)
"""Stair rise from the easiest to the hardest curriculum row [m]."""
TREAD_RANGE = (0.25, 0.35)
"""Tread depth drawn per stair patch [m]."""


def _with_random_tread(base: type) -> type:
  @dataclass(kw_only=True)
  class RandomTread(base):
    tread_range: tuple[float, float] = TREAD_RANGE
    """Each patch's step_width is drawn uniformly from this range [m]."""
    step_width: float = sum(TREAD_RANGE) / 2

    def function(self, difficulty: float, spec: mujoco.MjSpec, rng: np.random.Generator):
      patch = copy.copy(self)
      patch.step_width = float(rng.uniform(*self.tread_range))
      return base.function(patch, difficulty, spec, rng)

  RandomTread.__name__ = RandomTread.__qualname__ = f"RandomTread{base.__name__}"
  return RandomTread


RandomTreadPyramidStairsCfg = _with_random_tread(BoxPyramidStairsTerrainCfg)
RandomTreadInvertedPyramidStairsCfg = _with_random_tread(BoxInvertedPyramidStairsTerrainCfg)


SUB_TERRAINS = ("flat", "rough", "stairs_up", "stairs_down")
"""The training sub-terrains, by name."""


def stairs_terrain_cfg(*, num_rows: int = 10, num_cols: int = 20) -> TerrainGeneratorCfg:
  """The training curriculum: 30 % ascending and 30 % descending stairs, rough and flat."""
  stairs = dict(step_height_range=STEP_HEIGHT_RANGE, platform_width=2.0, border_width=1.0)
  return TerrainGeneratorCfg(
    size=(8.0, 8.0),
    border_width=20.0,
    num_rows=num_rows,
    num_cols=num_cols,
    curriculum=True,
    sub_terrains={
      "flat": flat(proportion=0.1),
      "rough": random_rough(proportion=0.3, noise_range=(0.01, 0.06)),
      # Named from the robot's spawn at the patch centre: a pyramid's flights lead down from
      # its top platform, an inverted pyramid's lead up out of its pit.
      "stairs_up": RandomTreadInvertedPyramidStairsCfg(proportion=0.3, **stairs),
      "stairs_down": RandomTreadPyramidStairsCfg(proportion=0.3, **stairs),
    },
    add_lights=True,
  )
