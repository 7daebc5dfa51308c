"""FastStair's mjlab MDP terms (the rest come from mjlab.envs.mdp and mjlab.tasks.velocity.mdp)."""

from faststair.tasks.mdp.curriculums import penalty_curriculum
from faststair.tasks.mdp.foothold_command import FootholdCommand, FootholdCommandCfg
from faststair.tasks.mdp.observations import (
  base_height,
  elevation_map,
  foothold_target_b,
  joint_acc,
  joint_torques,
)
from faststair.tasks.mdp.rewards import (
  base_height_wrt_feet_exp,
  base_lin_acc_l2,
  feet_phase_height_exp,
  feet_phase_travel_exp,
  feet_stumble,
  feet_swing_height,
  foothold_tracking_exp,
  gait_contact_phase_match,
  joint_power_l1,
  torque_rate_l2,
  track_planar_velocity_exp,
  track_yaw_rate_exp,
)

__all__ = [
  "FootholdCommand",
  "FootholdCommandCfg",
  "base_height",
  "base_height_wrt_feet_exp",
  "base_lin_acc_l2",
  "elevation_map",
  "feet_phase_height_exp",
  "feet_phase_travel_exp",
  "feet_stumble",
  "feet_swing_height",
  "foothold_target_b",
  "foothold_tracking_exp",
  "gait_contact_phase_match",
  "joint_acc",
  "joint_power_l1",
  "joint_torques",
  "penalty_curriculum",
  "torque_rate_l2",
  "track_planar_velocity_exp",
  "track_yaw_rate_exp",
]
