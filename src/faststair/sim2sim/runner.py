"""`faststair sim2sim`: an exported policy in plain MuJoCo (CPU) through ONNX Runtime.

The robot is built from the same description as in training (mjlab's entity config, compiled
by plain MuJoCo, not MuJoCo Warp), the scene's stairs are box geoms, the policy runs at its
control rate (its metadata's ``control_dt``: 50 Hz for the G1, 100 Hz for Oli; decimation =
control_dt / physics dt, a whole number) and MuJoCo's position actuators close the PD loop at
the physics rate. The actor observation is rebuilt term by term from the policy's metadata
(names, sizes, clips, scales) exactly as mjlab builds it in training (`faststair.tasks`), from
the state after the control step's last physics step (``mj_forward`` refreshes sensors and
sites, as mjlab's step does before its observations); the elevation map by ray casting
(`faststair.sim2sim.raycast`) or through the head camera, both turned into the observation by
`faststair.perception.map_obs.relative_map` (unknown cells at the clock's stance sole).
`tests/sim2sim/test_parity.py` holds the two observations equal term by term.

Scenes:
- stairs15: a 15 cm flight up, a landing, the flight down; the forward command goes from 0 up
  to 1.6 m/s and back (paper Fig. 8). Writes commanded vs measured forward velocity (CSV, PNG).
- tower: a 33-step spiral staircase with 17 cm rise (the paper's Canton Tower run: 12 s);
  reports whether the robot reached the top, the time it took and its peak speed.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import mujoco
import numpy as np

from faststair.perception.map_obs import relative_map
from faststair.robots.spec import RobotSpec
from faststair.sim2sim.raycast import MujocoMapScan
from faststair.sim2sim.scenes import StairsLayout, TowerLayout, add_stairs, add_tower
from faststair.utils.errors import FastStairInputError
from faststair.utils.frames import quat_of_yaw, world_to_yaw_xy, yaw_of_matrix, yaw_of_quat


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


class Sim2Sim:
  """One robot, one scene, one ONNX policy."""

  def __init__(
    self,
    policy: Path,
    scene: str | mujoco.MjModel,
    gait_freq: float = 1.25,
    perception: str = "ground-truth",
    robot_description: Path | None = None,
    robot: str | None = None,
  ):
    """`scene`: a scene name (``stairs15``, ``tower``), or a compiled model that already holds
    the robot (entity ``robot``, e.g. an mjlab env's ``sim.mj_model``) and its terrain (geom
    group 0), used as it is: the parity test runs sim2sim on mjlab's own terrain."""
    import onnxruntime as ort

    from faststair.rl.export import PolicyMetadata

    # Every entry used below is there and well-formed, or this names the file and the entry.
    self.meta = PolicyMetadata.from_onnx(policy)
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    self.policy_runtime = ort.InferenceSession(
      str(policy), opts, providers=["CPUExecutionProvider"]
    )
    self.input_name = self.policy_runtime.get_inputs()[0].name
    self.obs_dim = int(self.policy_runtime.get_inputs()[0].shape[1])
    from faststair.robots import robot_spec

    # The robot the policy was exported for, from the description it was trained on unless
    # another copy is given.
    if robot is not None and robot != self.meta.robot:
      raise FastStairInputError(
        f"{policy} was exported for robot {self.meta.robot!r}, --robot is {robot!r}"
      )
    self.robot = robot_spec(self.meta.robot, robot_description or self.meta.robot_description)
    if isinstance(scene, mujoco.MjModel):
      self.model, self.layout = scene, None
    else:
      self.model, self.layout = build_model(self.robot, scene)
    control = self.meta.control
    self.control_dt = control.control_dt
    if abs(self.model.opt.timestep - control.physics_dt) > 1e-9:
      raise FastStairInputError(
        f"the policy was trained at a {control.physics_dt} s physics step, the robot's "
        f"task now uses {self.model.opt.timestep} s"
      )
    # Physics steps per policy step as in training. The metadata's rate is whole (`ControlRate`
    # refuses a period that is no whole number of physics steps, or a decimation that
    # contradicts it), and its physics step is this model's.
    self.decimation = control.decimation
    self.clip_actions = self.meta.clip_actions
    self._check_observation_processing()
    self.data = mujoco.MjData(self.model)
    self.gait_freq = gait_freq
    self._index()
    self.planner_cfg = self.robot.planner
    self.map_scan = MujocoMapScan(self.model, self.planner_cfg)
    if perception not in ("ground-truth", "camera"):
      raise ValueError(f"perception must be 'ground-truth' or 'camera', got {perception!r}")
    self.perception = perception
    self.map_errors: list[tuple[float, float]] = []
    """Per control step with the camera: (RMSE over observed cells [m], coverage)."""
    self.perception_ms: list[float] = []
    self.reset()

  def _index(self) -> None:
    m = self.model
    jid = {m.joint(i).name.removeprefix("robot/"): i for i in range(m.njnt)}
    names = self.meta.joint_names
    unknown = [n for n in names if n not in jid]
    if unknown:
      raise FastStairInputError(f"the policy's joints {unknown} are not in the robot model")
    self.qadr = np.array([m.jnt_qposadr[jid[n]] for n in names])
    self.vadr = np.array([m.jnt_dofadr[jid[n]] for n in names])
    self.default = np.array(self.meta.default_joint_pos, dtype=np.float64)
    act_of_joint = {int(m.actuator_trnid[a, 0]): a for a in range(m.nu)}
    self.act_names = list(self.meta.action_joint_names)
    self.act_ids = np.array([act_of_joint[jid[n]] for n in self.act_names])
    default_by_name = dict(zip(names, self.default, strict=True))
    self.act_default = np.array([default_by_name[n] for n in self.act_names])
    scale = self.meta.action_scale
    self.act_scale = np.broadcast_to(np.asarray(scale, dtype=np.float64), (len(self.act_names),))
    self.gyro = self.model.sensor("robot/imu_ang_vel")
    # The map hangs from the base body's frame, as mjlab's ray sensor does.
    self.base_body = m.body(f"robot/{self.robot.base_body}").id
    self.sole_sites = np.array([m.site(f"robot/{s}").id for s in self.robot.foot_sites])

  def _check_observation_processing(self) -> None:
    """mjlab's pipeline per term is compute, noise, clip, scale, delay, history; sim2sim does
    the clip and the scale (noise is training-only), and refuses a history it would not keep."""
    names = self.meta.observation_names
    history = self.meta.observation_terms_history_length
    kept = {n: h for n, h in zip(names, history, strict=True) if h}
    if kept:
      raise FastStairInputError(
        f"sim2sim keeps no observation history; the policy's terms have {kept}"
      )
    self.obs_clip = [
      None if (c[0] == -math.inf and c[1] == math.inf) else c
      for c in self.meta.observation_terms_clip
    ]

  def reset(self) -> None:
    if self.model.nkey:
      mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
    else:
      mujoco.mj_resetData(self.model, self.data)
    if self.layout is None:  # a given model: where its keyframe stands the robot
      yaw = self.base_yaw()
    elif isinstance(self.layout, TowerLayout):
      # On the ground at angle 0 on the walking radius, facing the climb; the first riser is
      # the layout's run-up ahead, so no robot geom touches a step at t = 0.
      x, y, yaw = self.layout.start_pose
      self.data.qpos[0:2] = (x, y)
    else:
      yaw = 0.0
      self.data.qpos[0:2] = (0.0, 0.0)
    self.data.qpos[3:7] = quat_of_yaw(yaw)
    self.data.qpos[self.qadr] = self.default
    mujoco.mj_forward(self.model, self.data)
    self.last_action = np.zeros(len(self.act_names), dtype=np.float32)
    self.phase = 0.0
    self.time = 0.0
    if self.perception == "camera":
      from faststair.sim2sim.camera import HeadCamera

      self.camera = HeadCamera(self.model, self.robot)

  # --- state ------------------------------------------------------------------------------
  def base_yaw(self) -> float:
    return float(yaw_of_quat(self.data.qpos[3:7]))

  def forward_speed(self) -> float:
    return float(world_to_yaw_xy(self.data.qvel[0:2], self.base_yaw())[0])

  def projected_gravity(self) -> np.ndarray:
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, self.data.qpos[3:7])
    return rot.reshape(3, 3).T @ np.array([0.0, 0.0, -1.0])

  def fallen(self) -> bool:
    return self.projected_gravity()[2] > -0.5 or self.data.qpos[2] < self.lowest_sole() + 0.35

  def lowest_sole(self) -> float:
    return min(self.data.site(f"robot/{s}").xpos[2] for s in self.robot.foot_sites)

  @property
  def swing_left(self) -> bool:
    """The clock's swing foot, as in training: the left one for phase in [0, 1/2)."""
    return self.phase < 0.5

  def stance_sole_z(self) -> float:
    """Height of the clock's stance sole (the right one while the left swings)."""
    import torch

    from faststair.planner.gait import stance_foot

    feet_z = torch.tensor(self.data.site_xpos[self.sole_sites, 2])[None]
    return float(stance_foot(feet_z, torch.tensor([self.swing_left]))[0])

  def set_state(
    self,
    qpos: np.ndarray,
    qvel: np.ndarray,
    *,
    last_action: np.ndarray | None = None,
    phase: float | None = None,
  ) -> None:
    """Put the robot in a given state (e.g. one copied from training) and refresh everything
    derived from it (sensors, sites, contacts), as mjlab's step does before its observations.
    `last_action` is in the policy's action order, `phase` the gait clock's in [0, 1)."""
    self.data.qpos[:] = qpos
    self.data.qvel[:] = qvel
    if last_action is not None:
      self.last_action = np.asarray(last_action, dtype=np.float32).copy()
    if phase is not None:
      self.phase = float(phase) % 1.0
    mujoco.mj_forward(self.model, self.data)

  # --- observation ------------------------------------------------------------------------
  def observation_terms(self, command: np.ndarray) -> dict[str, np.ndarray]:
    """The actor's terms by name, in the metadata's order, clipped and scaled as mjlab does
    (``[dim]`` each, float32 like the observation)."""
    terms = {
      "command": lambda: command,
      "base_ang_vel": lambda: self.data.sensordata[self.gyro.adr[0] : self.gyro.adr[0] + 3],
      "projected_gravity": self.projected_gravity,
      "joint_pos": lambda: self.data.qpos[self.qadr] - self.default,
      "joint_vel": lambda: self.data.qvel[self.vadr],
      "actions": lambda: self.last_action,
      "gait_clock": lambda: np.array(
        [math.sin(2 * math.pi * self.phase), math.cos(2 * math.pi * self.phase)]
      ),
      "elevation_map": self.map_observation,
    }
    out = {}
    scales = self.meta.observation_terms_scale
    layout = self.meta.observation_layout
    for (name, dim), scale, clip in zip(layout, scales, self.obs_clip, strict=True):
      if name not in terms:
        raise FastStairInputError(f"sim2sim cannot build the observation term {name!r}")
      value = np.asarray(terms[name](), dtype=np.float64)
      if clip is not None:
        value = np.clip(value, *clip)
      value = value * np.asarray(scale, dtype=np.float64)
      if value.shape != (dim,):
        raise ValueError(
          f"observation term {name!r} has {value.shape}, the policy expects ({dim},)"
        )
      out[name] = value.astype(np.float32)
    return out

  def observation(self, command: np.ndarray) -> np.ndarray:
    """The actor observation ``[1, D]`` the policy takes."""
    obs = np.concatenate(list(self.observation_terms(command).values()))[None]
    if obs.shape[1] != self.obs_dim:
      raise ValueError(f"observation has {obs.shape[1]} values, the policy takes {self.obs_dim}")
    return obs

  def map_observation(self) -> np.ndarray:
    """The ``elevation_map`` term ``[H * W]``: training's `relative_map` of the world map
    (ray-cast or camera), unknown cells at the clock's stance sole."""
    import torch

    heights = torch.tensor(self.world_map())[None]
    base_z = torch.tensor([self.data.xpos[self.base_body, 2]])
    stance_z = torch.tensor([self.stance_sole_z()], dtype=torch.float64)
    return relative_map(heights, base_z, stance_z)[0].numpy().ravel()

  def world_map(self) -> np.ndarray:
    """The policy's elevation map (world heights ``[H, W]``, NaN = unknown)."""
    base = self.data.xpos[self.base_body]
    # mjlab's yaw alignment: the body x axis, levelled.
    yaw = float(yaw_of_matrix(self.data.xmat[self.base_body].reshape(3, 3)))
    truth = self.map_scan.world_heights(self.data, base, yaw)
    if self.perception == "ground-truth":
      return truth
    start = time.perf_counter()
    fused = self.camera.update(self.data, base, yaw, self.time)
    self.perception_ms.append(1e3 * (time.perf_counter() - start))
    seen = np.isfinite(fused) & np.isfinite(truth)
    rmse = float(np.sqrt(np.mean((fused[seen] - truth[seen]) ** 2))) if seen.any() else float("nan")
    self.map_errors.append((rmse, float(seen.mean())))
    return fused

  # --- stepping ---------------------------------------------------------------------------
  def step(self, command: np.ndarray) -> float:
    """One control step; returns the compute time (observation + inference) [s]."""
    start = time.perf_counter()
    obs = self.observation(command)
    action = self.policy_runtime.run(None, {self.input_name: obs})[0][0]
    compute = time.perf_counter() - start
    if self.clip_actions is not None:
      action = np.clip(action, -self.clip_actions, self.clip_actions)
    self.data.ctrl[self.act_ids] = self.act_default + self.act_scale * action
    self.last_action = action.astype(np.float32)
    for _ in range(self.decimation):
      mujoco.mj_step(self.model, self.data)
    # mj_step computes sensors and sites before integrating: without this the next
    # observation's gyro, sole heights and map would be one physics step old (mjlab calls
    # forward() before its observations).
    mujoco.mj_forward(self.model, self.data)
    self.time += self.control_dt
    self.phase = (self.phase + self.gait_freq * self.control_dt) % 1.0
    return compute


def build_model(robot: RobotSpec, scene: str) -> tuple[mujoco.MjModel, StairsLayout | TowerLayout]:
  """The robot (mjlab's entity description, compiled by plain MuJoCo) in the scene, with the
  robot's solver options (`RobotSpec.mujoco_options`: timestep, integrator, cone, iterations,
  ...), which the stair task keeps (tests/tasks/test_solver_options.py)."""
  from mjlab.scene import Scene, SceneCfg

  builders = {"stairs15": add_stairs, "tower": add_tower}
  if scene not in builders:
    raise ValueError(f"unknown scene {scene!r}; scenes: {sorted(builders)}")
  spec = Scene(SceneCfg(entities={"robot": robot.entity_cfg()}), device="cpu").spec
  layout = builders[scene](spec)
  model = spec.compile()
  robot.mujoco_options().apply(model)
  return model, layout


def tower_command(
  sim: Sim2Sim, v: float, *, yaw_rate_limit: float = 0.8, feedforward_limit: float = 0.7
) -> np.ndarray:
  """The twist [v_x, 0, w_z] that follows the tower's walking circle counter-clockwise.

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
  layout = sim.layout
  x, y, z = sim.data.qpos[0:3]
  r, angle = math.hypot(x, y), layout.angle_of(x, y)
  R = layout.walk_radius
  v = min(v, feedforward_limit * R)
  if angle >= layout.riser_angle(layout.steps) and z > layout.top_height:
    v = 0.0
  desired = angle + math.pi / 2 + math.atan(1.5 * (r - R))
  err = math.atan2(math.sin(desired - sim.base_yaw()), math.cos(desired - sim.base_yaw()))
  wz = float(np.clip(v / R + 2.0 * err, -yaw_rate_limit, yaw_rate_limit))
  return np.array([v, 0.0, wz])
