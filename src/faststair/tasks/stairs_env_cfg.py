"""The FastStair stair-running task: one factory, `stairs_env_cfg(robot, spec, play)`.

It starts from the robot's own mjlab velocity task (for the G1, mjlab's tuned
``Mjlab-Velocity-Rough-Unitree-G1``: its reward set is the baseline) and adds what the paper
adds: the stair curriculum, the planner's elevation map, the gait clock, the planner in the
loop with the foothold reward, Table I's stage weights, the paper's command bands and
observation split, and its domain randomisation.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

from mjlab.envs import ManagerBasedRlEnvCfg
from mjlab.envs import mdp as envs_mdp
from mjlab.envs.mdp import dr
from mjlab.managers.event_manager import EventTermCfg
from mjlab.managers.observation_manager import ObservationGroupCfg, ObservationTermCfg
from mjlab.managers.reward_manager import RewardTermCfg
from mjlab.managers.scene_entity_config import SceneEntityCfg
from mjlab.managers.termination_manager import TerminationTermCfg
from mjlab.sensor import ContactMatch, ContactSensorCfg, ObjRef, RayCastSensorCfg
from mjlab.tasks.velocity import mdp as vel_mdp
from mjlab.tasks.velocity.mdp import UniformVelocityCommandCfg
from mjlab.terrains import TerrainEntityCfg
from mjlab.terrains.config import flat
from mjlab.utils.noise import UniformNoiseCfg as Unoise

from faststair.robots import RobotSpec
from faststair.robots.spec import control_decimation
from faststair.tasks import mdp
from faststair.tasks.mdp.amp_state import amp_state_b
from faststair.tasks.mdp.events import geom_restitution
from faststair.tasks.mdp.sensors import MapScanSensorCfg, RaisedGridPatternCfg
from faststair.tasks.names import (
  ACTOR_GROUP,
  AMP_GROUP,
  CRITIC_GROUP,
  ELEVATION_MAP_TERM,
  FOOTHOLD_COMMAND,
  FOOTHOLD_REWARD,
  GAIT_CONTACT_TERM,
  HEAD_DEPTH,
  MAP_SCAN,
  RESET_BASE,
  TWIST_COMMAND,
)
from faststair.tasks.stages import (
  ANG_VEL_Z,
  COMMAND_RESAMPLE_S,
  LIN_VEL_Y,
  PRETRAIN,
  TABLE_I,
  StageSpec,
  check_disturbance_scale,
  check_gait_contact_weight,
)
from faststair.terrain.generators import (
  TREAD_RANGE,
  RandomTreadInvertedPyramidStairsCfg,
  RandomTreadPyramidStairsCfg,
  stairs_terrain_cfg,
)

if TYPE_CHECKING:
  from faststair.tasks.mdp.twist_command import TwistProfile

ACTOR_TERMS = (
  "command",
  "base_ang_vel",
  "projected_gravity",
  "joint_pos",
  "joint_vel",
  "actions",
  "gait_clock",
  ELEVATION_MAP_TERM,
)
"""Actor observation layout, in order (paper Sec. III-B-1, deployable on the robot)."""
CRITIC_EXTRA_TERMS = (
  "base_lin_vel",
  "base_height",
  "foot_contact_forces",
  "joint_acc",
  "joint_torques",
  "foothold_target",
)
"""Privileged terms the critic sees after the actor's (noise-free) ones."""


STAIRS_MIN_NCONMAX = 96
"""Contacts per world the stair task allocates at least (see `stairs_env_cfg`)."""


def stairs_env_cfg(
  robot: RobotSpec, spec: StageSpec = PRETRAIN, play: bool = False
) -> ManagerBasedRlEnvCfg:
  """The stair task for `robot` at the training stage `spec` (a `faststair.tasks.stages`
  spec such as ``PRETRAIN``, or a name's, `stage_spec`; `play`: no noise, pushes or curriculum; the
  foothold command's debug visuals on)."""
  cfg = robot.velocity_env_cfg(play)
  planner = robot.planner
  # MuJoCo Warp refuses to start when the model's rest pose (every robot at the world origin,
  # before the first reset) already has more contacts than nconmax, and on this terrain the
  # origin can lie inside a flight: up to 72 contacts for the G1 (mjlab's rough task: 70) over
  # 60 terrain seeds, 117 for Oli. Contacts past nconmax at run time would be dropped too.
  cfg.sim.nconmax = max(cfg.sim.nconmax or 0, STAIRS_MIN_NCONMAX)
  cfg.decimation = control_decimation(robot.control_dt, cfg.sim.mujoco.timestep)

  # Terrain: the stair curriculum (play keeps mjlab's play grid settings).
  terrain_gen = stairs_terrain_cfg()
  if play:
    terrain_gen.curriculum = False
    terrain_gen.num_rows = terrain_gen.num_cols = 5
  cfg.scene.terrain = TerrainEntityCfg(
    terrain_type="generator", terrain_generator=terrain_gen, max_init_terrain_level=3
  )

  # Map scan: the planner's 37 x 25 yaw-aligned grid, replacing mjlab's coarser scan.
  map_scan = MapScanSensorCfg(
    name=MAP_SCAN,
    frame=ObjRef(type="body", name=robot.base_body, entity="robot"),
    ray_alignment="yaw",
    pattern=RaisedGridPatternCfg(size=planner.map_size, resolution=planner.resolution),
    max_distance=3.0,
    exclude_parent_body=True,
    include_geom_groups=(0,),
  )
  base_contact = ContactSensorCfg(
    name="base_contact",
    primary=ContactMatch(
      mode="body", pattern=rf"^({robot.base_body}|{robot.torso_body})$", entity="robot"
    ),
    secondary=ContactMatch(mode="body", pattern="terrain"),
    fields=("found",),
    reduce="netforce",
    num_slots=1,
  )
  others = tuple(s for s in (cfg.scene.sensors or ()) if s.name != "terrain_scan")
  cfg.scene.sensors = (*others, map_scan, base_contact)

  # Commands: the paper's bands, resampled every 10 s; the gait clock + planner term.
  twist = cfg.commands[TWIST_COMMAND]
  assert isinstance(twist, UniformVelocityCommandCfg)
  twist.resampling_time_range = (COMMAND_RESAMPLE_S, COMMAND_RESAMPLE_S)
  twist.ranges.lin_vel_x = spec.lin_vel_x
  twist.ranges.lin_vel_y = LIN_VEL_Y
  twist.ranges.ang_vel_z = ANG_VEL_Z
  cfg.commands[FOOTHOLD_COMMAND] = mdp.FootholdCommandCfg(
    planner=planner,
    foot_sites=robot.foot_sites,
    sensor_name=MAP_SCAN,
    swing_clearance=robot.swing_clearance,
    resampling_time_range=(COMMAND_RESAMPLE_S, COMMAND_RESAMPLE_S),
    # The method's debug visuals (targets, swing reference, window, map, DCM) in play only:
    # mjlab draws them from its viewers and `render()`; training keeps no target history.
    debug_vis=play,
  )
  cfg.curriculum.pop("command_vel", None)  # the stage fixes the band

  _observations(cfg, play, spec.foothold_guidance, spec.style_from_motions)
  _rewards(cfg, robot, spec.weights())
  _events(cfg, robot, play)
  cfg.terminations["base_contact"] = TerminationTermCfg(
    func=vel_mdp.illegal_contact, params={"sensor_name": "base_contact"}
  )
  cfg.episode_length_s = int(1e9) if play else 20.0
  return cfg


def _observations(cfg: ManagerBasedRlEnvCfg, play: bool, guidance: bool, amp: bool) -> None:
  old = cfg.observations[ACTOR_GROUP].terms
  actor = {
    "command": old["command"],
    "base_ang_vel": old["base_ang_vel"],
    "projected_gravity": old["projected_gravity"],
    "joint_pos": old["joint_pos"],
    "joint_vel": old["joint_vel"],
    "actions": old["actions"],
    # mjlab's command observation: the foothold command's `command` is its gait clock.
    "gait_clock": ObservationTermCfg(
      func=envs_mdp.generated_commands, params={"command_name": FOOTHOLD_COMMAND}
    ),
    ELEVATION_MAP_TERM: ObservationTermCfg(
      func=mdp.elevation_map,
      params={"drop_prob": 0.0 if play else 0.05},
      noise=Unoise(n_min=-0.02, n_max=0.02),
    ),
  }
  assert tuple(actor) == ACTOR_TERMS
  critic = {
    name: ObservationTermCfg(func=t.func, params=dict(t.params)) for name, t in actor.items()
  }
  critic[ELEVATION_MAP_TERM] = ObservationTermCfg(func=mdp.elevation_map)
  critic["joint_pos"] = cfg.observations[CRITIC_GROUP].terms["joint_pos"]  # unbiased
  critic.update(
    base_lin_vel=ObservationTermCfg(func=envs_mdp.base_lin_vel),
    base_height=ObservationTermCfg(func=mdp.base_height),
    foot_contact_forces=cfg.observations[CRITIC_GROUP].terms["foot_contact_forces"],
    joint_acc=ObservationTermCfg(func=mdp.joint_acc, scale=1e-3),
    joint_torques=ObservationTermCfg(func=mdp.joint_torques, scale=1e-2),
    foothold_target=ObservationTermCfg(func=mdp.foothold_target_b),
  )
  assert tuple(critic)[len(ACTOR_TERMS) :] == CRITIC_EXTRA_TERMS
  if not guidance:
    del critic["foothold_target"]
  cfg.observations = {
    ACTOR_GROUP: ObservationGroupCfg(
      terms=actor, concatenate_terms=True, enable_corruption=not play
    ),
    CRITIC_GROUP: ObservationGroupCfg(
      terms=critic, concatenate_terms=True, enable_corruption=False
    ),
  }
  if amp:
    # The AMP baseline's discriminator input (`faststair.tasks.mdp.amp_state`): true states,
    # built like the clips' (no noise), read by `FastStairAmpPPO`, not by the networks.
    cfg.observations[AMP_GROUP] = ObservationGroupCfg(
      terms={"amp_state": ObservationTermCfg(func=amp_state_b)},
      concatenate_terms=True,
      enable_corruption=False,
    )


def _rewards(cfg: ManagerBasedRlEnvCfg, robot: RobotSpec, w: dict[str, float]) -> None:
  """mjlab's velocity rewards stay as the baseline; Table I's terms get the stage's weights."""
  r = cfg.rewards
  track = r["track_linear_velocity"]
  track.func, track.weight = mdp.track_planar_velocity_exp, w["track_linear_velocity"]
  if "foot_swing_height" in r:  # mjlab's, with its state cleared on reset
    r["foot_swing_height"].func = mdp.feet_swing_height
  # Table I term -> (function, params); its weight comes from the stage's column.
  terms = {
    "base_height_wrt_feet": (
      mdp.base_height_wrt_feet_exp,
      {"target": robot.base_height, "std": 0.1},
    ),
    "action_smoothness": (envs_mdp.action_acc_l2, {}),
    "joint_acc_l2": (envs_mdp.joint_acc_l2, {}),
    "joint_torques_l2": (envs_mdp.joint_torques_l2, {}),
    "torque_rate_l2": (mdp.torque_rate_l2, {}),
    "joint_power": (mdp.joint_power_l1, {}),
    "base_lin_acc_l2": (mdp.base_lin_acc_l2, {}),
    "projected_gravity_l2": (envs_mdp.flat_orientation_l2, {}),
    "feet_stumble": (mdp.feet_stumble, {}),
    FOOTHOLD_REWARD: (mdp.foothold_tracking_exp, {}),
  }
  for name, (func, params) in terms.items():
    r[name] = RewardTermCfg(func=func, weight=w[name], params=params)
  assert set(TABLE_I) <= set(r)


def _events(cfg: ManagerBasedRlEnvCfg, robot: RobotSpec, play: bool) -> None:
  """Paper Sec. IV-B: masses and inertias (base, waist, legs), friction, restitution, PD gains,
  pushes (velocity kicks) and force impulses. mjlab's reset, friction and CoM terms stay."""
  e = cfg.events
  e[RESET_BASE].params["pose_range"]["yaw"] = (-math.pi, math.pi)
  e["link_inertia"] = EventTermCfg(
    mode="startup",
    func=dr.pseudo_inertia,
    params={
      "alpha_range": (-0.1, 0.1),  # mass and inertia scaled together by e^(2 alpha)
      "asset_cfg": SceneEntityCfg("robot", body_names=robot.randomized_bodies),
    },
  )
  e["restitution"] = EventTermCfg(
    mode="startup",
    func=geom_restitution,
    params={
      "damping_ratio_range": (0.5, 1.0),
      "asset_cfg": SceneEntityCfg("robot", geom_names=robot.foot_geoms),
    },
  )
  e["pd_gains"] = EventTermCfg(
    mode="reset",
    func=dr.pd_gains,
    params={
      "kp_range": (0.85, 1.15),
      "kd_range": (0.85, 1.15),
      "asset_cfg": SceneEntityCfg("robot"),
    },
  )
  if play:
    e.pop("push_robot", None)
    return
  e["force_impulse"] = EventTermCfg(
    mode="step",
    func=envs_mdp.apply_body_impulse,
    params={
      "asset_cfg": SceneEntityCfg("robot", body_names=(robot.torso_body,)),
      "force_range": (-60.0, 60.0),
      "torque_range": (-5.0, 5.0),
      "duration_s": (0.05, 0.2),
      "cooldown_s": (3.0, 8.0),
    },
  )


def use_camera_perception(cfg: ManagerBasedRlEnvCfg, robot: RobotSpec) -> ManagerBasedRlEnvCfg:
  """Feed the actor the map the robot would build from its head camera (paper Sec. III-C)
  instead of the ray-cast truth: a simulated D435i on the head (`HeadDepthPatternCfg`) and
  the fused map (`faststair.tasks.mdp.camera_map.fused_camera_map`) in the ``elevation_map``
  slot. The planner keeps the true map (it only shapes training rewards)."""
  from faststair.perception import DepthCameraCfg
  from faststair.tasks.mdp.camera_map import fused_camera_map
  from faststair.tasks.mdp.sensors import HeadDepthPatternCfg

  body, mount, pitch = robot.head_camera
  camera = RayCastSensorCfg(
    name=HEAD_DEPTH,
    frame=ObjRef(type="body", name=body, entity="robot"),
    ray_alignment="base",
    pattern=HeadDepthPatternCfg(mount_pos=mount, pitch_deg=pitch),
    max_distance=1.5 * DepthCameraCfg().max_depth,
    exclude_parent_body=True,
    include_geom_groups=(0,),
  )
  cfg.scene.sensors = (*(cfg.scene.sensors or ()), camera)
  cfg.observations[ACTOR_GROUP].terms[ELEVATION_MAP_TERM] = ObservationTermCfg(
    func=fused_camera_map
  )
  return cfg


def single_staircase(
  cfg: ManagerBasedRlEnvCfg,
  *,
  rise: float,
  up: bool,
  platform_width: float,
  tread: float | None = None,
  border_width: float = 1.0,
  size: tuple[float, float] | None = None,
  num_cols: int = 1,
) -> ManagerBasedRlEnvCfg:
  """Put the task on one staircase instead of the curriculum grid (in place; returns `cfg`).

  One row of `num_cols` patches of the same staircase, side by side, with the curriculum off
  and mjlab's play-mode ``randomize_terrain`` reset event dropped (it would move each reset
  robot to a random patch). The robots spawn at a patch's centre: with `up` it is an inverted
  pyramid, whose flights lead up out of the central pit; otherwise a pyramid, whose flights
  lead down from its top platform (`platform_width` wide). Every flight rises `rise`; the
  tread is `tread`, or drawn per patch from `TREAD_RANGE`. `size` is the patch's (default the
  curriculum's 8 m x 8 m), `border_width` the flat frame around the flights.
  """
  stairs_cls = RandomTreadInvertedPyramidStairsCfg if up else RandomTreadPyramidStairsCfg
  gen = cfg.scene.terrain.terrain_generator
  gen.sub_terrains = {
    "stairs": stairs_cls(
      proportion=1.0,
      step_height_range=(rise, rise),
      tread_range=(tread, tread) if tread is not None else TREAD_RANGE,
      platform_width=platform_width,
      border_width=border_width,
    )
  }
  return _one_patch(cfg, size, num_cols)


DISTURBANCE_EVENTS = ("push_robot", "force_impulse")
"""The training's external disturbances (paper Sec. IV-B): mjlab's velocity kicks and
FastStair's force and torque impulses on the torso."""


def scale_disturbances(cfg: ManagerBasedRlEnvCfg, scale: float) -> ManagerBasedRlEnvCfg:
  """Multiply the disturbances' magnitudes by `scale` in [0, 1] (in place; returns `cfg`): the
  pushes' velocity-kick ranges and the impulses' force and torque ranges. Their timing (a kick
  every 1-3 s, an impulse every 3-8 s for 0.05-0.2 s) is kept; 0 removes both events.

  A lever of the CPU recipe. The paper names the disturbances (Sec. IV-B), not their size;
  scale 1 is mjlab's kicks and FastStair's impulses, the default. At tens of samples per
  GPU's thousand, a fresh policy that cannot yet recover from a 0.5 m/s
  kick falls every ~3 s and never sees a long episode (docs/learning.md gives the measurement).
  """
  check_disturbance_scale(scale)
  if scale == 1.0:
    return cfg
  if scale == 0.0:
    for name in DISTURBANCE_EVENTS:
      cfg.events.pop(name, None)
    return cfg
  if "push_robot" in cfg.events:
    kicks = cfg.events["push_robot"].params["velocity_range"]
    cfg.events["push_robot"].params["velocity_range"] = {
      axis: (lo * scale, hi * scale) for axis, (lo, hi) in kicks.items()
    }
  if "force_impulse" in cfg.events:
    params = cfg.events["force_impulse"].params
    for key in ("force_range", "torque_range"):
      lo, hi = params[key]
      params[key] = (lo * scale, hi * scale)
  return cfg


def add_gait_contact_reward(cfg: ManagerBasedRlEnvCfg, weight: float) -> ManagerBasedRlEnvCfg:
  """Add the gait-contact reward `mdp.gait_contact_phase_match` at `weight` (in place; returns
  `cfg`); 0 leaves the config as it is (the recipe).

  A lever of the CPU recipe, beside Table I (whose weights stay the paper's): the paper takes
  its reward formulation from its group's gait-adaptive baseline, which pays for stepping with
  the clock; in this task the policy observes the clock, but only the swing terms (penalties a
  standing robot never pays) and the tracking term speak of stepping. docs/learning.md gives
  the evidence.
  """
  check_gait_contact_weight(weight)
  if weight > 0.0:
    cfg.rewards[GAIT_CONTACT_TERM] = RewardTermCfg(func=mdp.gait_contact_phase_match, weight=weight)
  return cfg


def flat_ground(
  cfg: ManagerBasedRlEnvCfg, *, size: tuple[float, float] | None = None, num_cols: int = 1
) -> ManagerBasedRlEnvCfg:
  """Put the task on flat ground instead of the curriculum grid (in place; returns `cfg`):
  `single_staircase`'s layout (one row of `num_cols` patches of `size`, curriculum off, robots
  at a patch's centre) with mjlab's flat box as every patch; the map scans it as on stairs."""
  cfg.scene.terrain.terrain_generator.sub_terrains = {"flat": flat(proportion=1.0)}
  return _one_patch(cfg, size, num_cols)


def _one_patch(
  cfg: ManagerBasedRlEnvCfg, size: tuple[float, float] | None, num_cols: int
) -> ManagerBasedRlEnvCfg:
  gen = cfg.scene.terrain.terrain_generator
  if size is not None:
    gen.size = size
  gen.num_rows, gen.num_cols = 1, num_cols
  gen.curriculum = False
  cfg.scene.terrain.max_init_terrain_level = None  # one row: every robot on it
  cfg.events.pop("randomize_terrain", None)
  return cfg


def fixed_forward_command(
  cfg: ManagerBasedRlEnvCfg, vx: float | tuple[float, float], resample_s: float | None = None
) -> ManagerBasedRlEnvCfg:
  """Command forward speed only (in place; returns `cfg`): v_x drawn uniformly from `vx` (a
  range, or one speed), v_y = w_z = 0, and none of mjlab's special envs (heading control,
  standing, world-frame or forward-only commands, a start at the commanded velocity), so
  every robot gets exactly that command; redrawn every `resample_s` s (default: the task's
  period)."""
  twist = cfg.commands[TWIST_COMMAND]
  assert isinstance(twist, UniformVelocityCommandCfg)
  twist.heading_command = False
  twist.rel_standing_envs = twist.rel_heading_envs = 0.0
  twist.rel_world_envs = twist.rel_forward_envs = 0.0
  twist.init_velocity_prob = 0.0
  twist.ranges.lin_vel_x = (vx, vx) if isinstance(vx, int | float) else tuple(vx)
  twist.ranges.lin_vel_y = twist.ranges.ang_vel_z = (0.0, 0.0)
  twist.ranges.heading = None
  if resample_s is not None:
    twist.resampling_time_range = (resample_s, resample_s)
  return cfg


SCENE_REST_NCONMAX = 512
"""Contacts a sim-to-sim scene's world allocates at least (see `sim_to_sim_scene`)."""

NOMINAL_EVENTS = (RESET_BASE, "reset_robot_joints")
"""The events `sim_to_sim_scene` keeps: mjlab's reset of the base pose and the joints."""


def sim_to_sim_scene(
  cfg: ManagerBasedRlEnvCfg, scene: str, *, profile: TwistProfile, gait_freq: float
) -> ManagerBasedRlEnvCfg:
  """Put the play task on a sim-to-sim scene (in place; returns `cfg`): `faststair sim2sim`.

  - The terrain is the scene (`faststair.terrain.scenes.SceneTerrainCfg`) as the generator's
    one patch, centred on the world origin, without a border (the patch is its own ground).
  - The robot is the nominal one: every randomisation and disturbance event is dropped, and the
    reset puts the base at the scene's start pose (its layout's `start_pose`) at
    its default height and joints, at rest.
  - The ``twist`` command is `profile`'s (`faststair.tasks.mdp.twist_command`), the gait
    clock steps at `gait_freq` (training drew it per episode from its range).
  - What only training reads is dropped: the rewards and the critic's observation.
  Everything else (the actor's observation, terminations, the foothold command and its
  planner) is the task's, unchanged.
  """
  from faststair.tasks.mdp.twist_command import ScriptedTwistCommandCfg
  from faststair.terrain.scenes import SCENE_PATCH, SceneTerrainCfg, scene_layout

  # The patch's spawn origin is the start (x, y); the reset adds the base's default pose.
  yaw = scene_layout(scene).start_pose[2]
  # Before the first reset the robot stands at the world origin, inside the tower's column
  # (129 contacts for the G1, 155 for Oli), and MuJoCo Warp refuses to start when that rest
  # pose has more contacts than nconmax: room for them, in the one world a scene has.
  cfg.sim.nconmax = max(cfg.sim.nconmax or 0, SCENE_REST_NCONMAX)
  gen = cfg.scene.terrain.terrain_generator
  gen.sub_terrains = {scene: SceneTerrainCfg(scene=scene)}
  gen.border_width = 0.0
  _one_patch(cfg, SCENE_PATCH, 1)
  for name in [n for n in cfg.events if n not in NOMINAL_EVENTS]:
    cfg.events.pop(name)
  reset = cfg.events[RESET_BASE].params
  reset["pose_range"] = {"yaw": (yaw, yaw)}
  reset["velocity_range"] = {}
  joints = cfg.events["reset_robot_joints"].params
  joints["position_range"] = joints["velocity_range"] = (0.0, 0.0)
  twist = cfg.commands[TWIST_COMMAND]
  assert isinstance(twist, UniformVelocityCommandCfg)
  cfg.commands[TWIST_COMMAND] = ScriptedTwistCommandCfg(
    entity_name=twist.entity_name,
    resampling_time_range=(1e9, 1e9),
    ranges=dataclasses.replace(twist.ranges, heading=None),
    profile=profile,
  )
  foothold = cfg.commands[FOOTHOLD_COMMAND]
  foothold.gait_freq_range = (gait_freq, gait_freq)
  foothold.debug_vis = False  # mjlab's viewer markers: a run renders through MuJoCo's renderer
  # What only training reads: the rewards and the critic's observation (about 8 of a one-env
  # step's 19 ms of mjlab's managers on a CPU, against a 20 ms control period).
  cfg.rewards.clear()
  cfg.observations.pop(CRITIC_GROUP, None)
  cfg.observations.pop(AMP_GROUP, None)
  return cfg
