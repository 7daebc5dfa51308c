"""The stair task's manager term, sensor and group names, declared once: the task config names
its terms with these, and everything that looks a term up by name (eval, sim2sim, the hooks,
the benches, the walk levers) reads them from here. No imports: any layer above tasks may use it.

Some names are mjlab's own, kept by the task from mjlab's velocity task (``twist``,
``joint_pos``, ``reset_base``); the rest are FastStair's.
"""

# --- commands ---------------------------------------------------------------------------------
TWIST_COMMAND = "twist"
"""mjlab's velocity command (v_x, v_y, w_z in the base frame)."""
FOOTHOLD_COMMAND = "foothold"
"""`faststair.tasks.mdp.FootholdCommand`: the planner's target, the swing reference, the gait
clock."""

# --- sensors ----------------------------------------------------------------------------------
MAP_SCAN = "map_scan"
"""The elevation map's vertical ray cast (`faststair.tasks.mdp.sensors.MapScanSensor`)."""
FEET_CONTACT = "feet_ground_contact"
"""mjlab's G1 sole contact sensor (left, right), the gait and stance terms read it."""
HEAD_DEPTH = "head_depth"
"""The head camera's depth sensor of the camera-perception map."""

# --- observation groups and terms -----------------------------------------------------------------
ACTOR_GROUP = "actor"
"""The deployable observations (the policy's input)."""
CRITIC_GROUP = "critic"
"""The privileged observations of the critic."""
AMP_GROUP = "amp"
"""The AMP baseline's observation group (the robot's AMP state), beside actor and critic."""
ELEVATION_MAP_TERM = "elevation_map"
"""The actor's map term (`faststair.tasks.mdp.elevation_map`, or the camera map's)."""

# --- actions ------------------------------------------------------------------------------------
JOINT_POS_ACTION = "joint_pos"
"""mjlab's joint-position action term."""

# --- rewards, curriculum, events, terrain -----------------------------------------------------
FOOTHOLD_REWARD = "foothold"
"""Table I's foothold term, exp(-10 ||p_f - p_f^d||)."""
TRACK_LINEAR_VELOCITY_REWARD = "track_linear_velocity"
"""Table I's (and mjlab's) linear-velocity tracking term."""
TRACK_ANGULAR_VELOCITY_REWARD = "track_angular_velocity"
"""mjlab's angular-velocity tracking term (the baseline's, weight 2; `--walk.yaw-rate-tracking`
swaps its kernel)."""
GAIT_CONTACT_TERM = "gait_contact"
"""The reward `--gait-contact-weight` adds."""
FEET_PHASE_TERM = "feet_phase"
"""The reward `--walk.feet-phase-weight` adds."""
PENALTY_CURRICULUM_TERM = "penalty_curriculum"
"""The curriculum term `--walk.penalty-curriculum` adds."""
REFERENCE_INIT_TERM = "reference_init"
"""The reset event `--walk.reference-init` adds (after mjlab's base and joint resets)."""
RESET_BASE = "reset_base"
"""mjlab's root reset event, whose ``pose_range`` x, y and yaw the reference init draws from."""
ROUGH_TERRAIN = "rough"
"""The training grid's rough sub-terrain (`faststair.terrain.generators.SUB_TERRAINS`)."""
