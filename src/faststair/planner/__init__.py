"""FastStair's parallel DCM foothold planner (paper Sec. III-A): plain torch, no mjlab."""

from faststair.planner.config import (
  PlannerCfg,
  cell_centers,
  cell_coords,
  cell_index,
  centre_cell,
  height_at,
)
from faststair.planner.dcm import nominal_offset, nominal_step, offset_error_gain, sigma
from faststair.planner.gait import stance_foot, swing_foot
from faststair.planner.inputs import PlannerInputs
from faststair.planner.search import Footholds, plan_footholds
from faststair.planner.steepness import fill_unobserved, steepness_map
from faststair.planner.swing import bezier_swing, swing_apex

__all__ = [
  "Footholds",
  "PlannerCfg",
  "PlannerInputs",
  "cell_centers",
  "cell_coords",
  "cell_index",
  "centre_cell",
  "height_at",
  "fill_unobserved",
  "nominal_offset",
  "nominal_step",
  "offset_error_gain",
  "plan_footholds",
  "sigma",
  "stance_foot",
  "steepness_map",
  "swing_foot",
  "bezier_swing",
  "swing_apex",
]
