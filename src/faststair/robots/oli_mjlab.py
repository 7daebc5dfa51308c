"""LimX Oli in mjlab: the entity (actuators, collisions, initial state), its rough-terrain
velocity task (FastStair's baseline for Oli: mjlab's G1 velocity task with Oli's names) and its
`RobotSpec`. Every number that depends on the robot is read from the description at `path`
(`faststair.robots.oli`) or measured off the model (`faststair.robots.stance`).
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

from mjlab.actuator import BuiltinPositionActuatorCfg
from mjlab.entity import EntityArticulationInfoCfg, EntityCfg
from mjlab.envs import ManagerBasedRlEnvCfg
from mjlab.envs.mdp.actions import JointPositionActionCfg
from mjlab.sensor import ContactSensorCfg, ObjRef, RayCastSensorCfg
from mjlab.tasks.velocity.mdp import UniformVelocityCommandCfg
from mjlab.utils.spec_config import CollisionCfg

from faststair.planner import PlannerCfg
from faststair.robots.oli import (
  LEFT_SOLE,
  OLI_STANCE,
  RIGHT_SOLE,
  actuator_params,
  oli_entity_spec,
  resolve_description,
)
from faststair.robots.spec import RobotSpec, control_decimation
from faststair.robots.stance import Stance, measure_stance

BASE_BODY = "base_link"
TORSO_BODY = "waist_pitch_link"
FOOT_SITES = ("left_foot", "right_foot")
SOLES = (LEFT_SOLE, RIGHT_SOLE)
SOLE_EXPR = r"^(left|right)_sole_collision$"
CONTROL_DT = 0.01
"""Oli's policy period [s]: the paper's 100 Hz (Sec. IV-B), in the stair task and in Oli's
velocity task alike (see `oli_rough_env_cfg`)."""

# Self-collisions with condim 1, soles condim 3 with priority (mjlab's G1 FULL_COLLISION).
# The MJCF's 1 mm default contact margin goes: MuJoCo Warp's multi-CCD needs margin 0.
FULL_COLLISION = CollisionCfg(
  geom_names_expr=(".*_collision.*",),
  contype=1,
  conaffinity=1,
  condim={SOLE_EXPR: 3, ".*": 1},
  priority={SOLE_EXPR: 1, ".*": 0},
  friction={SOLE_EXPR: (0.6,)},
  margin=0.0,
)


@functools.cache
def oli_stance(root: Path) -> Stance:
  """Oli's stance geometry at `OLI_STANCE` (cached per description)."""
  model = oli_entity_spec(root, visual=False).compile()
  return measure_stance(
    model, OLI_STANCE, base_body=BASE_BODY, foot_sites=FOOT_SITES, sole_geoms=SOLES
  )


def oli_actuators(root: Path) -> tuple[BuiltinPositionActuatorCfg, ...]:
  """One position actuator group per distinct (armature, kp, kd, effort), in `OLI_JOINTS`
  order of first appearance: hips/knees, ankles/waist, head/wrists, shoulders/elbows."""
  groups: dict[tuple[float, ...], list[str]] = {}
  for name, (arm, kp, kd, effort, _vel) in actuator_params(root).items():
    groups.setdefault((arm, kp, kd, effort), []).append(name)
  return tuple(
    BuiltinPositionActuatorCfg(
      target_names_expr=tuple(names),
      stiffness=kp,
      damping=kd,
      effort_limit=effort,
      armature=arm,
    )
    for (arm, kp, kd, effort), names in groups.items()
  )


def oli_robot_cfg(path: str | os.PathLike | None = None) -> EntityCfg:
  """A fresh Oli entity: the serial-joint spec, 31 position actuators, full collisions, the
  knees-bent initial state with the soles on the ground."""
  root = resolve_description(path)
  return EntityCfg(
    init_state=EntityCfg.InitialStateCfg(
      pos=(0.0, 0.0, oli_stance(root).base_height + 0.005),
      joint_pos=dict(OLI_STANCE),
      joint_vel={".*": 0.0},
    ),
    collisions=(FULL_COLLISION,),
    spec_fn=functools.partial(oli_entity_spec, root),
    sort_actuators=True,  # ctrl (and action) order = joint order = `OLI_JOINTS`
    articulation=EntityArticulationInfoCfg(
      actuators=oli_actuators(root), soft_joint_pos_limit_factor=0.9
    ),
  )


def oli_action_scale(root: Path) -> dict[str, float]:
  """mjlab's G1 rule: one action unit asks for a quarter of the joint's effort limit,
  0.25 effort / kp [rad] (hips and knees 0.063 rad, ankles and waist 0.014 rad)."""
  return {n: 0.25 * effort / kp for n, (_a, kp, _kd, effort, _v) in actuator_params(root).items()}


def oli_rough_env_cfg(path: str | os.PathLike | None = None, play: bool = False):
  """Oli's rough-terrain velocity task: mjlab's ``unitree_g1_rough_env_cfg`` (its sensors,
  reward weights, pose tolerances, events and play overrides) with the G1's names, entity and
  scales replaced by Oli's. The foot sites (``left_foot``/``right_foot``) and ankle links
  (``*_ankle_roll_link``) have the G1's names already."""
  from mjlab.tasks.velocity.config.g1.env_cfgs import unitree_g1_rough_env_cfg

  root = resolve_description(path)
  cfg: ManagerBasedRlEnvCfg = unitree_g1_rough_env_cfg(play)
  # Oli's velocity task runs at the stair task's 100 Hz, not mjlab's 50 Hz: it is Oli's
  # baseline and the reference `faststair bench env` times the stair task against, and at
  # another rate the two would differ in physics steps per env step, not only in what
  # FastStair adds.
  cfg.decimation = control_decimation(CONTROL_DT, cfg.sim.mujoco.timestep)
  # Box soles and hands make up to 8 contacts a pair under multi-CCD (the G1's capsules: 2):
  # an Oli sunk into a flight reaches 117 (60 stair-terrain seeds), which the G1's 70 would
  # overflow.
  cfg.sim.nconmax = 160
  cfg.scene.entities = {"robot": oli_robot_cfg(root)}
  for sensor in cfg.scene.sensors or ():
    if sensor.name == "terrain_scan":
      assert isinstance(sensor, RayCastSensorCfg) and isinstance(sensor.frame, ObjRef)
      sensor.frame.name = BASE_BODY
    if sensor.name == "self_collision":
      assert isinstance(sensor, ContactSensorCfg)
      sensor.primary.pattern = sensor.secondary.pattern = BASE_BODY
  action = cfg.actions["joint_pos"]
  assert isinstance(action, JointPositionActionCfg)
  action.scale = oli_action_scale(root)
  cfg.viewer.body_name = TORSO_BODY
  twist = cfg.commands["twist"]
  assert isinstance(twist, UniformVelocityCommandCfg)
  twist.viz.z_offset = 1.45  # Oli is 1.65 m tall, the G1 1.3 m (mjlab: 1.15)
  cfg.events["foot_friction"].params["asset_cfg"].geom_names = SOLES
  cfg.events["base_com"].params["asset_cfg"].body_names = (TORSO_BODY,)
  for name in ("upright", "body_ang_vel"):
    cfg.rewards[name].params["asset_cfg"].body_names = (TORSO_BODY,)
  # The G1 has no head joints; Oli's 2-joint head gets the waist yaw's tolerances.
  pose = cfg.rewards["pose"].params
  pose["std_walking"][r".*head.*"] = 0.2
  pose["std_running"][r".*head.*"] = 0.3
  return cfg


def oli(description: str | os.PathLike | None = None) -> RobotSpec:
  """LimX Oli (HU_D04_01, 31 DoF) from the description at `description` (or
  $FASTSTAIR_OLI_DESCRIPTION). Planner z0, step width, foot size and the base-height target
  are measured at `OLI_STANCE` (`faststair.robots.stance`)."""
  root = resolve_description(description)
  stance = oli_stance(root)
  return RobotSpec(
    name="oli",
    entity_cfg=functools.partial(oli_robot_cfg, root),
    velocity_env_cfg=functools.partial(oli_rough_env_cfg, root),
    velocity_task_id="FastStair-Velocity-Rough-OLI",
    base_body=BASE_BODY,
    torso_body=TORSO_BODY,
    foot_sites=FOOT_SITES,
    foot_geoms=SOLES,
    planner=PlannerCfg(
      z0=round(stance.com_height, 3),
      step_width=round(stance.step_width, 3),
      pelvis_width=round(stance.step_width, 3),
      foot_size=(round(stance.foot_size[0], 3), round(stance.foot_size[1], 3)),
    ),
    base_height=round(stance.base_height, 3),
    control_dt=CONTROL_DT,
    randomized_bodies=(
      BASE_BODY,
      "waist_.*_link",
      ".*_hip_.*_link",
      ".*_knee_link",
      ".*_ankle_.*_link",
    ),
    # The D435i mount of LimX's URDF (``head_camera_joint``, commented out in the release) on
    # the head pitch link, looking 50 deg down as on the G1.
    head_camera=("head_pitch_link", (0.0745, 0.0175, 0.065), 50.0),
    joint_velocity_limits={n: p[4] for n, p in actuator_params(root).items()},
    description=root,
  )
