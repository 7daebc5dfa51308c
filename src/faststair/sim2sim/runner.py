"""`faststair sim2sim`: an exported policy through ONNX Runtime, on the task itself.

Sim-to-sim is the CPU engine's one-env case: the stair task of the policy's stage and robot
(`faststair.tasks.stairs_env_cfg.stairs_env_cfg`, play mode) is built for one robot on a scene
of `faststair.terrain.scenes` instead of the curriculum grid (`sim_to_sim_scene`: the nominal
robot, a scripted twist command, a fixed gait frequency) and run on MuJoCo C, the CPU engine
(`--engine mujoco`, which `auto` takes), or on mjlab (`--engine mjlab`: MuJoCo Warp, a second
simulator for a policy trained on the CPU engine; the camera-perception variant's). Nothing of
the task is rebuilt here: the actor observation, its clips and scales, the gait clock, the map
scan, the foothold planner and the fall test (the task's terminations) are the task's terms,
in mjlab's step order; only the policy runs outside, from its ONNX file, as on the robot.

Scenes:
- stairs15: a 15 cm flight up, a landing, the flight down; the forward command goes from 0 up
  to 1.6 m/s and back (paper Fig. 8). Writes commanded vs measured forward velocity (CSV, PNG).
- tower: a 33-step spiral staircase with 17 cm rise (the paper's Canton Tower run: 12 s);
  reports whether the robot reached the top, the time it took and its peak speed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import torch

from faststair.tasks.names import (
  ACTOR_GROUP,
  ELEVATION_MAP_TERM,
  FOOTHOLD_COMMAND,
  JOINT_POS_ACTION,
  TWIST_COMMAND,
)
from faststair.terrain.scenes import StairsLayout, TowerLayout, scene_layout
from faststair.utils.errors import FastStairInputError
from faststair.utils.frames import world_to_yaw_xy

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnvCfg

  from faststair.robots.spec import RobotSpec
  from faststair.tasks.mdp.twist_command import TwistProfile
  from faststair.tasks.stages import StageSpec

CommandProfile = Callable[["Sim2Sim"], np.ndarray]
"""The run's command: the simulator (its time and robot state) -> twist (v_x, v_y, w_z)."""


def stairs_profile(t: float, v_max: float) -> float:
  """Forward command of the stairs15 run: 0 for 2 s, up to v_max over 8 s, 3 s at v_max, back
  to 0 over 8 s, then 0."""
  if t < 2.0:
    return 0.0
  if t < 10.0:
    return v_max * (t - 2.0) / 8.0
  if t < 13.0:
    return v_max
  if t < 21.0:
    return v_max * (21.0 - t) / 8.0
  return 0.0


def stand_still(sim: Sim2Sim) -> np.ndarray:
  """The command of a run that gives none: stand (the twist zero)."""
  del sim
  return np.zeros(3)


DEPLOYMENT_ENTRIES = (
  "joint_names",
  "default_joint_pos",
  "joint_stiffness",
  "joint_damping",
  "action_scale",
  "observation_terms_scale",
  "observation_terms_clip",
  "observation_terms_history_length",
  "observation_terms_flatten_history_dim",
)
"""The export's entries the task applies around the policy, checked against the built task."""


def _first_difference(exported, built, path: str = "") -> tuple[str, object, object] | None:
  """Where `exported` and `built` (nested numbers, strings, lists) differ: (index path, the
  exported value, the built one), or None. Numbers agree to 1e-6 relative; a single number
  stands for a list of equal ones (mjlab writes a uniform scale either way)."""
  seq = (list, tuple)
  if isinstance(exported, seq) or isinstance(built, seq):
    a = list(exported) if isinstance(exported, seq) else [exported] * len(built)
    b = list(built) if isinstance(built, seq) else [built] * len(a)
    if len(a) != len(b):
      return path, f"{len(a)} values", f"{len(b)}"
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
      found = _first_difference(x, y, f"{path}[{i}]")
      if found is not None:
        return found
    return None
  if isinstance(exported, str) or isinstance(built, str) or isinstance(exported, bool):
    return None if exported == built else (path, exported, built)
  x, y = float(exported), float(built)
  return None if x == y or math.isclose(x, y, rel_tol=1e-6, abs_tol=1e-9) else (path, x, y)


def sim2sim_engine(engine: str, perception: str) -> str:
  """The engine a run takes: `engine`, or for ``auto`` the CPU engine (mjlab for the camera,
  whose depth rays are not vertical); the camera on ``mujoco`` is refused by name."""
  if engine not in ("auto", "mujoco", "mjlab"):
    raise FastStairInputError(f"--engine must be auto, mujoco or mjlab; got {engine!r}")
  if engine == "auto":
    return "mjlab" if perception == "camera" else "mujoco"
  if engine == "mujoco" and perception == "camera":
    raise FastStairInputError(
      "--perception camera: the camera's depth rays run on --engine mjlab only"
    )
  return engine


def sim2sim_env_cfg(
  robot: RobotSpec,
  spec: StageSpec,
  scene: str,
  *,
  profile: TwistProfile,
  gait_freq: float,
  camera: bool = False,
) -> ManagerBasedRlEnvCfg:
  """The play task of the stage `spec` for `robot` on `scene`, one robot
  (`sim_to_sim_scene`), its map from the head camera with `camera` (`use_camera_perception`)."""
  from faststair.tasks.stairs_env_cfg import sim_to_sim_scene, stairs_env_cfg, use_camera_perception

  cfg = stairs_env_cfg(robot, spec, play=True)
  cfg.scene.num_envs = 1
  cfg.seed = 0
  sim_to_sim_scene(cfg, scene, profile=profile, gait_freq=gait_freq)
  # A run ends at the first termination: no auto-reset, so its terminal state stays readable.
  cfg.auto_reset = False
  if camera:
    use_camera_perception(cfg, robot)
  return cfg


class Sim2Sim:
  """One robot on one scene, driven by one ONNX policy, on the task's own env."""

  def __init__(
    self,
    policy: Path,
    scene: str,
    gait_freq: float = 1.25,
    perception: str = "ground-truth",
    robot_description: Path | None = None,
    robot: str | None = None,
    command: CommandProfile = stand_still,
    engine: str = "auto",
  ):
    """`command` is asked for the twist after every control step (and at the reset), where the
    task's command terms run; the policy acts on it in the next step. `engine`: ``mujoco``
    (MuJoCo C), ``mjlab`` (MuJoCo Warp) or ``auto`` (mujoco, or mjlab for the camera, whose
    depth rays are not vertical)."""
    import onnxruntime as ort

    from faststair.rl.export import PolicyMetadata
    from faststair.robots import robot_spec

    # Every entry used below is there and well-formed, or this names the file and the entry.
    self.meta = PolicyMetadata.from_onnx(policy)
    if robot is not None and robot != self.meta.robot:
      raise FastStairInputError(
        f"{policy} was exported for robot {self.meta.robot!r}, --robot is {robot!r}"
      )
    if perception not in ("ground-truth", "camera"):
      raise ValueError(f"perception must be 'ground-truth' or 'camera', got {perception!r}")
    self.engine = sim2sim_engine(engine, perception)
    # The robot the policy was exported for, from the description it was trained on unless
    # another copy is given.
    self.robot = robot_spec(self.meta.robot, robot_description or self.meta.robot_description)
    if self.engine == "mjlab" and self.robot.second_simulator is not None:
      # The second simulator also models the contacts as the robot's source does (the G1's
      # seven capsules per sole, where the task trains on two): a real sim-to-sim step.
      self.robot = self.robot.second_simulator()
    self.layout: StairsLayout | TowerLayout = scene_layout(scene)
    self.scene, self.perception, self.gait_freq = scene, perception, gait_freq
    self.command = command
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    self.policy_runtime = ort.InferenceSession(
      str(policy), opts, providers=["CPUExecutionProvider"]
    )
    self.input_name = self.policy_runtime.get_inputs()[0].name
    self.clip_actions = self.meta.clip_actions
    self.act_names = list(self.meta.action_joint_names)
    self.env = self._build_env()
    try:
      self._check_task(policy)
      self._index()
      self.reset()
    except BaseException:
      self.env.close()
      raise

  # --- the env ----------------------------------------------------------------------------
  def _build_env(self):
    """The policy's stage of the task on the scene, one robot, on `engine`."""
    from faststair.engines import make_env

    control = self.meta.control
    cfg = sim2sim_env_cfg(
      self.robot,
      self.meta.spec,
      self.scene,
      profile=self._twist,
      gait_freq=self.gait_freq,
      camera=self.perception == "camera",
    )
    if abs(cfg.sim.mujoco.timestep - control.physics_dt) > 1e-9:
      raise FastStairInputError(
        f"the policy was trained at a {control.physics_dt} s physics step, the robot's "
        f"task now uses {cfg.sim.mujoco.timestep} s"
      )
    return make_env(cfg, "cpu", engine=self.engine, threads=1)

  def _check_task(self, policy: Path) -> None:
    """The task built here gives the observation and takes the action the policy was
    exported with, at its rate (a policy of another task version is refused by name)."""
    env, meta = self.env, self.meta
    om = env.observation_manager
    layout = tuple(
      (name, int(dim[0]))
      for name, dim in zip(
        om.active_terms[ACTOR_GROUP], om.group_obs_term_dim[ACTOR_GROUP], strict=True
      )
    )
    if layout != tuple(meta.observation_layout):
      raise FastStairInputError(
        f"{policy} takes the actor observation {list(meta.observation_layout)}; the task "
        f"builds {list(layout)}"
      )
    joints = list(env.action_manager.get_term(JOINT_POS_ACTION).target_names)
    if joints != self.act_names:
      raise FastStairInputError(
        f"{policy} acts on the joints {self.act_names}; the task's action is {joints}"
      )
    if abs(env.step_dt - meta.control.control_dt) > 1e-9:
      raise FastStairInputError(
        f"{policy} runs every {meta.control.control_dt} s; the task steps every {env.step_dt} s"
      )
    # What the task applies around the policy (observation scales, clips and history, the
    # action's scale and offset, the PD gains) must be what it was exported with: the export
    # records mjlab's deployment entries, read here off the built env the same way.
    from mjlab.rl.exporter_utils import get_base_metadata

    built = get_base_metadata(env, "")
    for key in DEPLOYMENT_ENTRIES:
      where = _first_difference(getattr(meta, key), built[key])
      if where is not None:
        raise FastStairInputError(
          f"{policy} was exported with {key}{where[0]} = {where[1]}; the task builds "
          f"{where[2]} (a policy of another task version or robot description)"
        )
    self.control_dt = float(env.step_dt)
    self.decimation = int(env.cfg.decimation)

  def _index(self) -> None:
    env = self.env
    self.robot_entity = env.scene["robot"]
    self.foothold = env.command_manager.get_term(FOOTHOLD_COMMAND)
    self.twist = env.command_manager.get_term(TWIST_COMMAND)
    # mjlab's compiled model (with the robot's meshes: it renders) and a copy of the robot's
    # state in it, refreshed after every control step: `data` (contacts, sites, time).
    self.model = env.sim.mj_model
    self.data = mujoco.MjData(self.model)
    self.base_body = self.model.body(f"robot/{self.robot.base_body}").id
    self.camera_map = None
    if self.perception == "camera":
      self.camera_map = env.observation_manager.get_term_cfg(ACTOR_GROUP, ELEVATION_MAP_TERM).func
    self.map_errors: list[tuple[float, float]] = []
    """Per control step with the camera: (RMSE over the cells both know [m], coverage)."""
    self.perception_ms: list[float] = []
    """Per control step with the camera: the fusion's wall time [ms]."""

  def _twist(self, env) -> torch.Tensor:
    """The twist command term's profile: `command` of this simulator, ``[1, 3]``."""
    return torch.as_tensor(np.asarray(self.command(self), dtype=np.float32))[None]

  def _sync_data(self) -> None:
    """`data` <- env 0's state (positions, velocities, controls, time), forwarded."""
    sim_data = self.env.sim.data
    self.data.qpos[:] = sim_data.qpos[0].cpu().numpy()
    self.data.qvel[:] = sim_data.qvel[0].cpu().numpy()
    self.data.ctrl[:] = sim_data.ctrl[0].cpu().numpy()
    self.data.time = self.time
    mujoco.mj_forward(self.model, self.data)

  def reset(self) -> None:
    """The task's reset (`env.reset()`): the robot at the scene's start, the clock at 0."""
    self.done = False
    self.obs, _ = self.env.reset()
    self._sync_data()

  def close(self) -> None:
    self.env.close()

  # --- state ------------------------------------------------------------------------------
  @property
  def time(self) -> float:
    """Seconds since the reset [s] (the task's episode clock): after a control step, and in
    the command profile it runs, the time the next step starts."""
    return float(self.env.episode_length_buf[0]) * self.control_dt

  @property
  def phase(self) -> float:
    """The task's gait clock, in [0, 1)."""
    return float(self.foothold.phase[0])

  @property
  def swing_left(self) -> bool:
    """The clock's swing foot, as in training: the left one for phase in [0, 1/2)."""
    return self.phase < 0.5

  def base_pos(self) -> np.ndarray:
    """The base (root link) position in the world ``[3]`` [m]."""
    return self.robot_entity.data.root_link_pos_w[0].double().cpu().numpy()

  def base_yaw(self) -> float:
    """The base's heading [rad] (mjlab's: its x axis, levelled)."""
    return float(self.robot_entity.data.heading_w[0])

  def forward_speed(self) -> float:
    """The base's velocity along its heading [m/s]."""
    v_w = self.robot_entity.data.root_link_lin_vel_w[0, :2].double().cpu().numpy()
    return float(world_to_yaw_xy(v_w, self.base_yaw())[0])

  def lowest_sole(self) -> float:
    """Height of the lower sole site [m]."""
    return float(self.foothold.feet_w()[0, :, 2].min())

  def fallen(self) -> bool:
    """Whether the last control step ended the episode: one of the task's terminations (the
    fall tests of training: tilt past 70 deg, the base or torso on the terrain). The env does
    not reset itself: the state is the terminal one."""
    return self.done

  def observation(self) -> np.ndarray:
    """The actor observation ``[1, D]`` the policy takes next: the task's own."""
    return self.obs[ACTOR_GROUP].cpu().numpy()

  def commanded(self) -> np.ndarray:
    """The twist command in effect ``[3]`` (v_x, v_y, w_z)."""
    return self.twist.command[0].double().cpu().numpy()

  # --- stepping ---------------------------------------------------------------------------
  def step(self) -> float:
    """One control step of the env; returns the policy's inference time [s] (the observation
    is the env's, computed in its previous step). After a step that ended the episode
    (`fallen`), `reset()` before the next."""
    if self.done:
      raise RuntimeError("the episode ended in the last step; reset() before stepping on")
    obs = self.observation()
    start = time.perf_counter()
    action = self.policy_runtime.run(None, {self.input_name: obs})[0]
    compute = time.perf_counter() - start
    if self.clip_actions is not None:
      action = np.clip(action, -self.clip_actions, self.clip_actions)
    self.obs, _, terminated, truncated, _ = self.env.step(torch.as_tensor(action))
    self.done = bool(terminated[0] | truncated[0])
    self._sync_data()
    if self.camera_map is not None:
      self._map_quality()
    return compute

  def _map_quality(self) -> None:
    """The camera's fused map against the map scan's truth at the same step."""
    fused = self.camera_map.last_map[0]
    truth = self.foothold.heights_w[0]
    seen = torch.isfinite(fused) & torch.isfinite(truth)
    rmse = float((fused - truth)[seen].square().mean().sqrt()) if seen.any() else math.nan
    self.map_errors.append((rmse, float(seen.float().mean())))
    self.perception_ms.append(self.camera_map.last_ms)


def tower_command(
  layout: TowerLayout,
  base_pos: np.ndarray,
  yaw: float,
  v: float,
  *,
  yaw_rate_limit: float = 0.8,
  feedforward_limit: float = 0.7,
) -> np.ndarray:
  """The twist [v_x, 0, w_z] that follows the tower's walking circle counter-clockwise, for
  the base at `base_pos` ``[3]`` (world) heading `yaw`, at speed `v`.

  With the base at radius r and angle theta, heading psi, and R the walking radius:
    v_x = min(v, feedforward_limit * R), 0 once the base is up on the top landing;
    w_z = clip(v_x / R + 2 wrap(psi_d - psi), -yaw_rate_limit, yaw_rate_limit),
    psi_d = theta + pi / 2 + atan(1.5 (r - R)),
  i.e. the circle's own yaw rate v_x / R plus a heading correction towards the tangent, turned
  inwards when the base is outside the circle (outwards when inside). The clip at 0.8 rad/s
  keeps the command 0.2 rad/s inside the trained band (ANG_VEL_Z = +-1 rad/s), so the
  policy's own yaw tracking error has headroom too; the speed cap keeps the feed-forward v_x / R
  at most 0.7 rad/s, 0.1 rad/s under the clip for the corrections whatever --max-speed asks
  (on the default tower, R = 2.4 m, the cap is 1.68 m/s, so 1.6 m/s runs uncapped at
  v / R = 0.67 rad/s). Stopping on the landing keeps the robot from running off its end.
  """
  x, y, z = base_pos
  r, angle = math.hypot(x, y), layout.angle_of(x, y)
  R = layout.walk_radius
  v = min(v, feedforward_limit * R)
  if angle >= layout.riser_angle(layout.steps) and z > layout.top_height:
    v = 0.0
  desired = angle + math.pi / 2 + math.atan(1.5 * (r - R))
  err = math.atan2(math.sin(desired - yaw), math.cos(desired - yaw))
  wz = float(np.clip(v / R + 2.0 * err, -yaw_rate_limit, yaw_rate_limit))
  return np.array([v, 0.0, wz])
