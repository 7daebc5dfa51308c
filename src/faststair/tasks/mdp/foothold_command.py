"""The planner in the loop: gait clock, DCM, foothold search and swing reference per step.

Every control step, for each environment (paper Sec. III-A, III-B-2):
  1. the gait clock advances: phase phi += f dt, the left foot swings for phi in [0, 1/2),
     the right one for [1/2, 1); swing duration T = 1 / (2 f), time since lift-off t;
  2. the elevation map comes from the yaw-aligned ray-cast grid (37 x 25, planner layout);
  3. the DCM xi = c + c_dot / omega0, omega0 = sqrt(g / z0), from the base CoM state;
  4. the VHIP slope k = (h(nominal target) - h(stance)) / T, clipped to the paper's [-1, 1];
  5. `plan_footholds` gives u_T; the target is [u_T, h_z] in the world;
  6. p_f^d = Bezier(lift-off, apex, target) at the phase of the *next* step, (t + dt) / T.
The target is re-planned every step from the current DCM (as the paper does), so it follows
the robot's actual state rather than a plan frozen at lift-off.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import torch

from faststair.planner import PlannerCfg, bezier_swing, height_at, plan_footholds
from faststair.planner.dcm import nominal_step

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv

from mjlab.managers.command_manager import CommandTerm, CommandTermCfg


@dataclass(kw_only=True)
class FootholdCommandCfg(CommandTermCfg):
  """Gait clock + planner command term; its `command` is the clock [sin 2 pi phi, cos 2 pi phi]."""

  planner: PlannerCfg
  """Planner parameters (robot-specific: z0, step width, foot size)."""
  foot_sites: tuple[str, str]
  """(left, right) sole sites of the robot entity."""
  entity_name: str = "robot"
  sensor_name: str = "elevation_map"
  """Ray-cast grid sensor in the planner's layout (yaw-aligned, base-centred)."""
  twist_name: str = "twist"
  """Velocity command term whose [v_x, v_y] the planner follows."""
  gait_freq_range: tuple[float, float] = (1.0, 1.5)
  """Stepping frequency f [Hz] per environment (paper Sec. IV-B); resampled with the timer."""
  swing_clearance: float = 0.08
  """Apex clearance over the higher of lift-off and landing heights [m]."""
  resampling_time_range: tuple[float, float] = field(default=(10.0, 10.0))
  compile_planner: bool | None = None
  """torch.compile the search; None: on CUDA only (fewer kernel launches at 4096 envs; on a
  CPU the one-off compile costs more than a smoke run gains)."""

  def build(self, env: ManagerBasedRlEnv) -> FootholdCommand:
    return FootholdCommand(self, env)


class FootholdCommand(CommandTerm):
  cfg: FootholdCommandCfg

  def __init__(self, cfg: FootholdCommandCfg, env: ManagerBasedRlEnv):
    super().__init__(cfg, env)
    self.robot = env.scene[cfg.entity_name]
    self.sensor = env.scene[cfg.sensor_name]
    ids, names = self.robot.find_sites(cfg.foot_sites, preserve_order=True)
    if tuple(names) != tuple(cfg.foot_sites):
      raise ValueError(f"FootholdCommand: foot sites {cfg.foot_sites} not found, got {names}")
    self.site_ids = torch.tensor(ids, device=self.device)
    compile_ = cfg.compile_planner
    if compile_ is None:
      compile_ = str(self.device).startswith("cuda")
    self.planner_cfg = replace(cfg.planner, compile=compile_)
    n, dev = self.num_envs, self.device
    self.freq = torch.full((n,), sum(cfg.gait_freq_range) / 2, device=dev)
    self.phase = torch.zeros(n, device=dev)
    self.swing_left = torch.ones(n, dtype=torch.bool, device=dev)
    self.lift_off_w = torch.zeros(n, 3, device=dev)
    self.target_w = torch.zeros(n, 3, device=dev)
    """Planned landing point [u_T, h_z] in the world ``[B, 3]``."""
    self.desired_w = torch.zeros(n, 3, device=dev)
    """Swing reference p_f^d for the next control step, world ``[B, 3]``."""
    self.valid = torch.ones(n, dtype=torch.bool, device=dev)
    self.heights_w = torch.zeros(n, *cfg.planner.map_shape, device=dev)
    """Last noise-free elevation map (world heights, NaN = no hit) ``[B, H, W]``."""
    self.planner_ms = 0.0
    """Host wall time of the last planner call [ms]: exact on a CPU; on CUDA the launches only
    (no sync, so as not to stall the step). `faststair bench planner` times it synchronised."""
    self.metrics["planner_valid"] = torch.zeros(n, device=dev)
    self.metrics["foot_to_reference_m"] = torch.zeros(n, device=dev)
    self.metrics["planner_ms"] = torch.zeros(n, device=dev)
    self._check_sensor_layout()

  def _check_sensor_layout(self) -> None:
    h, w = self.cfg.planner.map_shape
    rays = self.sensor.num_rays_per_frame
    if rays != h * w:
      raise ValueError(
        f"FootholdCommand: sensor {self.cfg.sensor_name!r} has {rays} rays, the planner's "
        f"{self.cfg.planner.map_size} m map at {self.cfg.planner.resolution} m needs {h} x {w}"
      )

  @property
  def command(self) -> torch.Tensor:
    """Gait clock ``[B, 2]``: [sin(2 pi phi), cos(2 pi phi)]."""
    angle = 2 * math.pi * self.phase
    return torch.stack((torch.sin(angle), torch.cos(angle)), dim=-1)

  @property
  def swing_time(self) -> torch.Tensor:
    """Swing duration T = 1 / (2 f) ``[B]``."""
    return 0.5 / self.freq

  @property
  def time_in_swing(self) -> torch.Tensor:
    """Time since lift-off t ``[B]``."""
    return torch.remainder(self.phase, 0.5) / self.freq

  def feet_w(self) -> torch.Tensor:
    """(left, right) sole positions in the world ``[B, 2, 3]``."""
    return self.robot.data.site_pos_w[:, self.site_ids]

  def swing_foot_w(self) -> torch.Tensor:
    feet = self.feet_w()
    return torch.where(self.swing_left[:, None], feet[:, 0], feet[:, 1])

  def _resample_command(self, env_ids: torch.Tensor) -> None:
    self.freq[env_ids] = torch.empty(len(env_ids), device=self.device).uniform_(
      *self.cfg.gait_freq_range
    )

  def _update_metrics(self) -> None:
    self.metrics["planner_valid"] = self.valid.float()
    self.metrics["foot_to_reference_m"] = torch.linalg.norm(
      self.swing_foot_w() - self.desired_w, dim=-1
    )
    self.metrics["planner_ms"].fill_(self.planner_ms)

  def _update_command(self, env_ids: torch.Tensor | None) -> None:
    if env_ids is not None:
      # Reset: start each episode at a left lift-off from where the foot is.
      self.phase[env_ids] = 0.0
      self.swing_left[env_ids] = True
      feet = self.feet_w()[env_ids]
      self.lift_off_w[env_ids] = feet[:, 0]
      self.target_w[env_ids] = feet[:, 0]
      self.desired_w[env_ids] = feet[:, 0]
      return
    dt = self._env.step_dt
    self.phase = torch.remainder(self.phase + self.freq * dt, 1.0)
    swing_left = self.phase < 0.5
    lifted = swing_left != self.swing_left
    self.swing_left = swing_left
    self.lift_off_w = torch.where(lifted[:, None], self.swing_foot_w(), self.lift_off_w)
    self.replan(dt)

  def replan(self, dt: float) -> None:
    """Steps 2-6 of the module docstring for every environment."""
    cfg = self.planner_cfg
    data = self.robot.data
    base = data.root_link_pos_w
    yaw = data.heading_w
    cos, sin = torch.cos(yaw), torch.sin(yaw)

    def to_map(p_w: torch.Tensor) -> torch.Tensor:
      d = p_w[:, :2] - base[:, :2]
      return torch.stack((cos * d[:, 0] + sin * d[:, 1], -sin * d[:, 0] + cos * d[:, 1]), -1)

    self.heights_w = self.sensor_heights()
    omega0 = math.sqrt(cfg.gravity / cfg.z0)
    xi_w = data.root_com_pos_w[:, :2] + data.root_com_lin_vel_w[:, :2] / omega0
    feet = self.feet_w()
    stance_w = torch.where(self.swing_left[:, None], feet[:, 1], feet[:, 0])
    stance = to_map(stance_w)
    T = self.swing_time
    t = torch.minimum(self.time_in_swing, T)
    v_cmd = self._env.command_manager.get_command(self.cfg.twist_name)[:, :2]
    nominal = stance + nominal_step(v_cmd, T, cfg.step_width, self.swing_left)
    dz = height_at(cfg, self.heights_w, nominal) - height_at(cfg, self.heights_w, stance)
    k = torch.nan_to_num(dz / T, nan=0.0).clamp(-1.0, 1.0)
    start = time.perf_counter()
    out = plan_footholds(cfg, self.heights_w, to_map(xi_w), stance, t, T, k, v_cmd, self.swing_left)
    self.planner_ms = 1e3 * (time.perf_counter() - start)
    target_xy = base[:, :2] + torch.stack(
      (cos * out.xy[:, 0] - sin * out.xy[:, 1], sin * out.xy[:, 0] + cos * out.xy[:, 1]), -1
    )
    target_z = torch.where(out.valid, out.z, stance_w[:, 2])
    self.target_w = torch.cat((target_xy, target_z[:, None]), -1)
    self.valid = out.valid
    # Sole sites sit on the sole (the G1's 1.5 mm above ground in stance), so the terrain
    # height is the landing sole height.
    self.desired_w = bezier_swing(
      self.lift_off_w, self.target_w, (t + dt) / T, self.cfg.swing_clearance
    )

  def sensor_heights(self) -> torch.Tensor:
    """World terrain heights ``[B, H, W]`` (x-major, the planner's layout); NaN where no hit."""
    h, w = self.cfg.planner.map_shape
    data = self.sensor.data
    z = torch.where(data.distances >= 0, data.hit_pos_w[..., 2], torch.nan)
    # mjlab's grid pattern orders rays y-major (meshgrid "xy"): [W, H] -> [H, W].
    return z.view(-1, w, h).transpose(1, 2).contiguous()
